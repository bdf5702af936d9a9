"""jigless.skills."""
