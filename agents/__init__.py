"""The robot: its pure learning core (learners, brains, radio, sensing, randomness) and the
robot process that runs it on the bus (node, checkpoints, entry)."""
