"""fleetd: a fleet manager for multi-robot exploration and task navigation."""

__version__ = "0.1.0"
