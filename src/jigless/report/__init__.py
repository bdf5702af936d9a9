"""jigless.report."""
