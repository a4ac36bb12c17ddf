# Robustness suite (issue 15, item 3), an awkward scene: the easiest one there is. A 6 m x 5 m room
# (models/single_picture, made by models/make_models.py) with one 0.6 m x 0.4 m picture on the north wall
# (its face the plane y = 2.48, its centre 1.5 m up). The virtual camera (f = 1000 px) stands 2.5 m in front
# of it: the required density is its own, 1000²/2.5² = 0.16 Mpx/m², which a Kinect (f = 531 px) reaches
# within 531/1000 x 2.5 = 1.33 m of the picture (and no closer than its 0.5 m minimum range); from 1.0-1.3 m
# one Kinect's footprint (1.2-1.6 m wide) holds the whole picture.
# What it tests: one robot suffices, and the fleet has three more. CC must end with one aerial robot and
# NPDE ~0 and leave the other three unused (a ground robot's level Kinect at 0.45 m sees no higher than
# 0.45 + 1.33 tan 24 deg = 1.04 m from within reach: it cannot help).
name: single_picture
description: "Suite: one picture on a wall, one Kinect can cover it; 2 ground + 2 aerial (three spare)"
seed: 0
environment:
  models:
    - file: package://twin_models/single_picture/single_picture.sdf
virtual_camera:
  camera: {focal: 1000.0, pixel_size: [1.0, 1.0], fov_deg: [20.0, 15.0]}
  pose: {xyz: [0.0, -0.02, 1.5], look_at: [0.0, 2.48, 1.5]}
region:
  density: null  # the virtual camera's own (eq. 2): 0.157-0.160 Mpx/m² over the picture
  box: [-0.31, 2.47, 1.29, 0.31, 2.49, 1.71]  # the picture's face (the wall behind it, y = 2.5, is outside)
  samples: 2000
fleet:
  - type: ground
    count: 2
    camera: {focal: 531.0, pixel_size: [1.0, 1.0], fov_deg: [62.0, 48.0], range: [0.5, 5.0], resolution: [640, 480]}
    camera_height: 0.45
    camera_tilt_deg: 0.0
    clearance: 0.1
    xy_bounds: [[-2.6, -2.1], [2.6, 2.1]]
    starts: [[-2.0, -1.8, 90.0], [-1.2, -1.8, 90.0]]
  - type: aerial
    count: 2
    camera: {focal: 531.0, pixel_size: [1.0, 1.0], fov_deg: [62.0, 48.0], range: [0.5, 5.0], resolution: [640, 480]}
    camera_height: 0.1
    camera_tilt_deg: 0.0
    clearance: 0.1
    z_bounds: [0.5, 2.5]
    xy_bounds: [[-2.6, -2.1], [2.6, 2.1]]
    starts: [[1.2, -1.8, 1.0, 90.0], [2.0, -1.8, 1.0, 90.0]]
optimiser:
  algorithm: cc
  n: 1
  patience: 100  # paper, 3D: no improvement over 100 iterations
  target_npde: 0.01  # paper, 3D: stop below 1 %
