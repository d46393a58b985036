"""Estimation: the attitude observer (6.3)-(6.9) and the rate estimates the controllers need."""
