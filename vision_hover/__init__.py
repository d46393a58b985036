"""vision_hover: vision-in-the-loop quadrotor control (thesis Chapter 6) and the
truth-fed controllers of Chapters 2-5, on one PyBullet-simulated vehicle."""

__version__ = "0.1.0"
