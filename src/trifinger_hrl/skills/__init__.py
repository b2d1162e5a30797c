"""Skills: approach, grasp, carry and recover, as one state machine."""
