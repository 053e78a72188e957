"""The long-running loops the daemon owns: serving tasks alongside the fleet mission."""
