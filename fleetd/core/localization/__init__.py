"""Where each robot believes it is: the pose sources that feed mapping."""
