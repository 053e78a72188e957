"""The fleet: per-robot agents (map, costmap, navigator) and the missions that drive them."""
