# landmark board: centres in W [m] (z up, centroid at the origin, z = 0), disk radii [m]
frame: W
landmarks:
  - {id: 0, position_W: [2.0, 1.2, 0.0], radius: 0.7}
  - {id: 1, position_W: [-1.6, 1.6, 0.0], radius: 0.45}
  - {id: 2, position_W: [-2.0, -1.4, 0.0], radius: 0.45}
  - {id: 3, position_W: [1.6, -1.4, 0.0], radius: 0.45}
