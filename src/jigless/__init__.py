"""jigless: learning-based robotic assembly from a product's STEP file, in MuJoCo."""

__version__ = "0.1.0"
