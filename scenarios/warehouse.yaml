# A real scene nobody here authored: the AWS RoboMaker small warehouse (MIT-0), flattened to one OBJ without
# normals, in models/warehouse/ (LICENSE.txt beside it says where it comes from and how it was converted;
# summary.txt and scene.json describe it). Region: the pallet stack ClutteringC_01_027 (its suggested box and
# camera, scene.json).
name: warehouse
description: "Real scene: AWS small warehouse, pallet stack seen by a virtual camera; 2 ground + 2 aerial"
seed: 0
environment:
  models:
    - file: package://twin_models/warehouse/env.obj
      name: warehouse
      xyz: [0.0, 0.0, -0.034]  # its floor's top is at z = 0.034 in the file; twin's ground robots stand on z = 0
      rgba: [0.7, 0.68, 0.62, 1.0]
virtual_camera:
  camera: {focal: 1000.0, pixel_size: [1.0, 1.0], fov_deg: [60.0, 45.0]}
  pose: {xyz: [-0.5, 0.5, 3.466], look_at: [3.33, 3.83, 0.866]}  # the file's, 0.034 m lower
region:
  density: null
  box: [2.296, 2.94, -0.004, 4.356, 4.71, 1.716]  # scene.json's, 0.034 m lower
  samples: 2000
fleet:
  - type: ground
    count: 2
    camera: {focal: 531.0, pixel_size: [1.0, 1.0], fov_deg: [62.0, 48.0], range: [0.5, 5.0], resolution: [640, 480]}
    camera_height: 0.45
    xy_bounds: [[-2.0, 0.0], [6.5, 8.0]]
    starts: [[-1.5, 0.0, 45.0], [-0.5, 0.0, 45.0]]
  - type: aerial
    count: 2
    camera: {focal: 531.0, pixel_size: [1.0, 1.0], fov_deg: [62.0, 48.0], range: [0.5, 5.0], resolution: [640, 480]}
    z_bounds: [0.5, 3.5]
    xy_bounds: [[-2.0, 0.0], [6.5, 8.0]]
    starts: [[0.5, 1.0, 1.5, 45.0], [1.0, 2.0, 1.5, 45.0]]
optimiser:
  algorithm: cc
  n: 1
  patience: 100
  target_npde: 0.01
