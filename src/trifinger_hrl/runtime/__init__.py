"""The bottom of the controller: the policy interface and the episode loop."""
