"""The control API: the daemon socket's wire protocol (stdlib only; for the CLI and TUI)."""
