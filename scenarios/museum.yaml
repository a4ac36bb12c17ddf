# The museum of Sec. VI-B (Fig. 7, Table III): a user wants to see a painting at a higher resolution than any
# one robot's Kinect gives. The virtual camera (f = 1000 px, 35 x 30 deg) stands 2.6 m in front of the painting;
# the required density is its own (eq. 2 with s_i = s_v), about 1000²/2.6² = 0.15 Mpx/m², which a Kinect
# (f = 531 px) reaches only within 531/1000 x 2.6 = 1.4 m of the canvas. 4 ground + 4 aerial robots.
name: museum
description: "Sec. VI-B museum: painting on a wall, virtual camera density, 4 ground + 4 aerial robots"
seed: 0
environment:
  models:
    - file: package://twin_models/museum/museum.sdf
virtual_camera:
  camera: {focal: 1000.0, pixel_size: [1.0, 1.0], fov_deg: [35.0, 30.0]}
  pose: {xyz: [0.5, 0.36, 1.6], look_at: [0.5, 2.96, 1.6]}
region:
  density: null  # the virtual camera's own density
  samples: 2000
fleet:
  - type: ground
    count: 4
    camera: {focal: 531.0, pixel_size: [1.0, 1.0], fov_deg: [62.0, 48.0], range: [0.5, 5.0], resolution: [640, 480]}
    camera_height: 0.45
    camera_tilt_deg: 0.0  # a Kinect on a Create looks level: it cannot reach the painting at density (paper)
    clearance: 0.1
    xy_bounds: [[-3.9, -2.9], [3.9, 2.9]]
    starts: [[-3.0, -2.3, 0.0], [-2.2, -2.3, 0.0], [-1.4, -2.3, 0.0], [-0.6, -2.3, 0.0]]
  - type: aerial
    count: 4
    camera: {focal: 531.0, pixel_size: [1.0, 1.0], fov_deg: [62.0, 48.0], range: [0.5, 5.0], resolution: [640, 480]}
    camera_height: 0.1
    camera_tilt_deg: 0.0
    clearance: 0.1
    z_bounds: [0.5, 3.0]
    xy_bounds: [[-3.9, -2.9], [3.9, 2.9]]
    starts: [[1.0, -2.3, 1.0, 90.0], [1.8, -2.3, 1.0, 90.0], [2.6, -2.3, 1.0, 90.0], [3.4, -2.3, 1.0, 90.0]]
optimiser:
  algorithm: cc
  n: 1
  patience: 100  # paper, 3D: no improvement over 100 iterations
  target_npde: 0.01  # paper, 3D: stop below 1 %
