# The thesis's experimental camera (Section 6.6): Asctec Pelican, MT9V034-class 752x480 sensor,
# M12 lens with 2.1 mm focal length, 30 Hz.
# Intrinsics: f = 344.1 px, (cx, cy) = (368.6, 220.0) px (thesis Section 6.6).
# Distortion (OpenCV radial-tangential k1, k2, p1, p2, k3): the thesis gives none. We take the
# shape of a published calibration of the same 752x480 sensor behind an M12 lens (EuRoC MAV cam0:
# k1 = -0.283, k2 = 0.074, p1 = 1.9e-4, p2 = 1.8e-5) and strengthen the radial terms for the wider
# 2.1 mm lens (95 deg horizontal field of view): about 25 % barrel at the image corners. The model
# stays monotonic over the whole image (d r_d / d r_u >= 0.55), see docs/camera.md.
name: pelican
width: 752
height: 480
fx: 344.1
fy: 344.1
cx: 368.6
cy: 220.0
distortion: [-0.30, 0.09, 0.00019, 0.000018, 0.0]
rate_hz: 30.0
