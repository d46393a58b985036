# Low-resolution profile for the test suite: the pelican camera scaled by exactly 1/4
# (188x120, same field of view in both axes, same distortion in normalized coordinates).
# Pixel centres scale as c' = (c + 0.5) / 4 - 0.5.
name: ci
width: 188
height: 120
fx: 86.025
fy: 86.025
cx: 91.775
cy: 54.625
distortion: [-0.30, 0.09, 0.00019, 0.000018, 0.0]
rate_hz: 30.0
