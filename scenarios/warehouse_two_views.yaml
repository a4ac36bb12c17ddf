# Several viewers (issue 18): one fleet serves two virtual cameras in the real warehouse (models/warehouse,
# MIT-0), both from the regions of interest that came with the scene (scene.json, ROI 1 and ROI 2; heights
# 0.034 m lower, as in warehouse.yaml): the pallet stack in the middle of the hall and the pallet jack by the
# south wall, 13 m apart, so no robot serves both. Each viewer has its own region and required density (its
# own, eq. 2) and weighs the same in eq. (9). Bounds and starts come from the free space (`auto`).
name: warehouse_two_views
description: "Real scene: AWS small warehouse, two viewers (pallet stack, pallet jack); 3 ground + 3 aerial"
seed: 0
environment:
  models:
    - file: package://twin_models/warehouse/env.obj
      name: warehouse
      xyz: [0.0, 0.0, -0.034]  # its floor's top is at z = 0.034 in the file; twin's ground robots stand on z = 0
      rgba: [0.7, 0.68, 0.62, 1.0]
viewers:
  - name: pallet_stack  # ROI 1 of scene.json
    camera: {focal: 1000.0, pixel_size: [1.0, 1.0], fov_deg: [60.0, 45.0]}
    pose: {xyz: [-0.5, 0.5, 3.466], look_at: [3.33, 3.83, 0.866]}
    region: {density: null, box: [2.296, 2.94, -0.004, 4.356, 4.71, 1.716], samples: 1000}
    weight: 1.0
  - name: pallet_jack  # ROI 2 of scene.json
    camera: {focal: 1000.0, pixel_size: [1.0, 1.0], fov_deg: [60.0, 45.0]}
    pose: {xyz: [-0.2, -5.5, 2.766], look_at: [-0.21, -9.5, 0.466]}
    region: {density: null, box: [-0.784, -9.763, 0.002, 0.366, -9.233, 0.962], samples: 1000}
    weight: 1.0
fleet:
  - type: ground
    count: 3
    camera: {focal: 531.0, pixel_size: [1.0, 1.0], fov_deg: [62.0, 48.0], range: [0.5, 5.0], resolution: [640, 480]}
    camera_height: 0.45
    xy_bounds: auto
    starts: auto
  - type: aerial
    count: 3
    camera: {focal: 531.0, pixel_size: [1.0, 1.0], fov_deg: [62.0, 48.0], range: [0.5, 5.0], resolution: [640, 480]}
    z_bounds: [0.5, 3.5]
    xy_bounds: auto
    starts: auto
optimiser:
  algorithm: cc
  n: 2
  patience: 100
  target_npde: 0.01
