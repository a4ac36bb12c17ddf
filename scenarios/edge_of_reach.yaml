# Robustness suite (issue 15, item 3), an awkward scene: a region at the edge of the fleet's reach. A 6 m x 5 m
# room with walls 4.2 m tall (models/edge_of_reach), one 0.6 m x 0.4 m picture high on the north wall (its
# face the plane y = 2.48, its centre 3.3 m up). The virtual camera (f = 1000 px) stands 2.5 m in front of it at
# its height: the required density is 0.16 Mpx/m², a Kinect's within 1.33 m. The aerial robots fly no higher
# than 3.2 m (z_bounds), so their level Kinects (0.1 m under the body) are at most 3.1 m up, 0.2 m under the
# picture's centre. Facing the wall, one Kinect gives the whole picture its density (pixel_density swept over
# the picture's face) only with the camera 3.0-3.1 m up, the top 10 cm of the altitude range: at 3.1 m from
# 0.90-1.24 m off the wall within ±0.3 m of the picture's centre line, at 3.0 m from 1.13-1.20 m within
# ±0.2 m, at 2.95 m from nowhere. The ground robots' level Kinects at 0.45 m never reach it.
# What it tests: a region that is reachable, but only from a thin sliver of the search box at its upper bound:
# CC must find it (one aerial robot, NPDE ~0) rather than settle for a partial cover from lower down.
name: edge_of_reach
description: "Suite: a picture 3.3 m up, reachable only from the top of the drones' range; 2 ground + 2 aerial"
seed: 0
environment:
  models:
    - file: package://twin_models/edge_of_reach/edge_of_reach.sdf
virtual_camera:
  camera: {focal: 1000.0, pixel_size: [1.0, 1.0], fov_deg: [20.0, 15.0]}
  pose: {xyz: [0.0, -0.02, 3.3], look_at: [0.0, 2.48, 3.3]}
region:
  density: null  # the virtual camera's own (eq. 2): 0.157-0.160 Mpx/m² over the picture
  box: [-0.31, 2.47, 3.09, 0.31, 2.49, 3.51]  # the picture's face (the wall behind it, y = 2.5, is outside)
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
    z_bounds: [0.5, 3.2]  # the camera at most 3.1 m up: 0.2 m under the picture's centre
    xy_bounds: [[-2.6, -2.1], [2.6, 2.1]]
    starts: [[1.2, -1.8, 1.0, 90.0], [2.0, -1.8, 1.0, 90.0]]
optimiser:
  algorithm: cc
  n: 1
  patience: 100  # paper, 3D: no improvement over 100 iterations
  target_npde: 0.01  # paper, 3D: stop below 1 %
