"""The engines that play a game without the bus: scalar, batched over seeds, and as a
PettingZoo environment."""
