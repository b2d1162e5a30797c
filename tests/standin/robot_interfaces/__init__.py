"""Stand-in for the robot-side ``robot_interfaces`` package, for tests only."""
