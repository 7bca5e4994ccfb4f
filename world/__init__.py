"""The world: physics, cues, sensors and reward (the model), the engines that play games
without the bus, and the world process that runs the iteration clock on the bus."""
