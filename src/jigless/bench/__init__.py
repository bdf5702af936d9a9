"""jigless.bench."""
