"""The robotics core: world, simulation, mapping, costmap, planning, exploration, metrics."""
