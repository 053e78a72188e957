"""The TUI's widgets: header, map view, tables, events log."""
