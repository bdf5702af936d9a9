"""jigless.runs."""
