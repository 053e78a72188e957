"""Exploration metrics in sim time (Explore-Bench's definitions)."""
