"""jigless.sim."""
