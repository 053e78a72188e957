"""The TUI's screens (help)."""
