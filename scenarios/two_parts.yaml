# Robustness suite (issue 15, item 3), an awkward scene: a region in two separate parts. A 7 m x 5 m room
# (models/two_parts) with two 0.6 m x 0.4 m pictures on the north wall (faces the plane y = 2.48, centres
# 1.5 m up at x = -2.2 and x = 2.2: 3.8 m of bare wall between them). One wide virtual camera (f = 1200 px,
# 90 x 30 deg) 2.78 m in front of the wall's middle sees both; the region box spans both, but holds only the
# pictures' faces (the wall between them, y = 2.5, is outside it). Seen at 3.5 m and 38-44 deg off their
# normals, the pictures require its density, 0.103-0.127 Mpx/m², which a Kinect (f = 531 px) facing them
# reaches within 1.49-1.66 m; its footprint there is under 2 m wide, and both pictures span 5 m: no single
# robot covers both (one at 4.2 m would be wide enough, and far too coarse).
# What it tests: a disconnected region; CC must add a second robot (two aerial, NPDE ~0) rather than settle
# one robot between the parts or on one of them.
name: two_parts
description: "Suite: two pictures 4.4 m apart seen by one wide virtual camera, one region box; 2 ground + 3 aerial"
seed: 0
environment:
  models:
    - file: package://twin_models/two_parts/two_parts.sdf
virtual_camera:
  camera: {focal: 1200.0, pixel_size: [1.0, 1.0], fov_deg: [90.0, 30.0]}
  pose: {xyz: [0.0, -0.3, 1.5], look_at: [0.0, 2.48, 1.5]}
region:
  density: null  # the virtual camera's own (eq. 2)
  box: [-2.51, 2.47, 1.29, 2.51, 2.481, 1.71]  # both pictures' faces, not the wall (y = 2.5)
  samples: 2000
fleet:
  - type: ground
    count: 2
    camera: {focal: 531.0, pixel_size: [1.0, 1.0], fov_deg: [62.0, 48.0], range: [0.5, 5.0], resolution: [640, 480]}
    camera_height: 0.45
    camera_tilt_deg: 0.0
    clearance: 0.1
    xy_bounds: [[-3.1, -2.1], [3.1, 2.1]]
    starts: [[-2.4, -1.8, 90.0], [-1.6, -1.8, 90.0]]
  - type: aerial
    count: 3
    camera: {focal: 531.0, pixel_size: [1.0, 1.0], fov_deg: [62.0, 48.0], range: [0.5, 5.0], resolution: [640, 480]}
    camera_height: 0.1
    camera_tilt_deg: 0.0
    clearance: 0.1
    z_bounds: [0.5, 2.5]
    xy_bounds: [[-3.1, -2.1], [3.1, 2.1]]
    starts: [[0.8, -1.8, 1.0, 90.0], [1.6, -1.8, 1.0, 90.0], [2.4, -1.8, 1.0, 90.0]]
optimiser:
  algorithm: cc
  n: 1
  patience: 100  # paper, 3D: no improvement over 100 iterations
  target_npde: 0.01  # paper, 3D: stop below 1 %
