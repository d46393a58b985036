"""Episode runners: wire world, sensors, perception, estimation and control."""
