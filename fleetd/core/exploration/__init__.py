"""Exploration: frontier detection, goal blacklisting, the strategy protocol."""
