"""Camera model: profiles (K, distortion, resolution), projection, pan-tilt kinematics."""
