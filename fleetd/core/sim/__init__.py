"""Robot simulation: sensor and odometry messages, the narrow robot backend, the PyBullet world."""
