"""LeRobot plugin (work in progress)."""
