"""jigless.sim.robots."""
