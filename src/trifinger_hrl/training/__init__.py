"""Offline training of the contact planner: the gymnasium environment, the options, SB3's
callbacks, batched rounds, the actor's export and the re-grasp table's build."""
