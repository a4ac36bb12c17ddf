# Robustness suite (issue 15, item 3), an awkward scene: single_picture.yaml's room, picture and virtual camera,
# with a freestanding partition (models/picture_partition: 1.2 m wide, 2 m tall, 0.1 m thick) beside the
# picture, perpendicular to its wall: x in [0.45, 0.55], y in [1.25, 2.45], 15 cm right of the picture's edge.
# The required density is the virtual camera's own, 0.16 Mpx/m², which a Kinect reaches within 1.33 m of the
# picture. The partition blocks the stand-off positions on its side: an aerial robot (0.3 m sphere, 0.1 m
# clearance) in front of the picture (y > 1.25) must keep x <= 0.05, and from x > 0.45 the partition hides
# the picture. The virtual camera still sees the whole picture (its rays pass x <= 0.16 at y = 1.25).
# What it tests: half of the places from which one robot covers the picture are gone (occupied, or occluded);
# one aerial robot still covers it from the open side, and CC must find that and leave the other three unused.
name: picture_partition
description: "Suite: a picture with a partition beside it blocking half of the stand-offs; 2 ground + 2 aerial"
seed: 0
environment:
  models:
    - file: package://twin_models/picture_partition/picture_partition.sdf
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
