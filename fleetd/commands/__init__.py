"""The fleetd subcommands: each module parses nothing and prints what its command reports."""
