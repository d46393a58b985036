"""The simulated world: PyBullet plant, scene, rendering, sensors, and a numpy model."""
