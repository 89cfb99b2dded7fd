"""The viz service: Foxglove-ready transforms and scene entities computed from the robot's state."""
