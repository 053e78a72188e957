"""The plugins that ship with fleetd, one module per plugin."""
