"""Classical control: trajectories, kinematics and dynamics, joint control, grasp forces."""
