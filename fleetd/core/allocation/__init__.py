"""Assignment of robots to targets (frontier goals or tasks) by traversable distance."""
