"""jigless.planning."""
