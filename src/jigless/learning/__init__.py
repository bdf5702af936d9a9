"""Learners: networks and training loops that act on sensor data (never on simulator ground truth)."""
