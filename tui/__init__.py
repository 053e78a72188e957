"""The Textual terminal UI: a client of the fleetd daemon."""
