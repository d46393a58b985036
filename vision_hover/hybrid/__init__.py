"""Hybrid take-off and landing of a planar quadrotor on a slope (thesis Chapter 5).

Frames (Chapter 5 only, altitude up): inertial {I} = (x right, z up); slope frame
{L} rotated by beta (the slope rises towards +x); theta is the body angle measured
clockwise from {I} (thrust direction (sin theta, cos theta)). Gear A is the
uphill gear, the pivot of the TL/TLs modes. See docs/chapter5.md.
"""
