# Robustness suite (issue 15, item 3), an awkward scene: the whole scene on a raised floor. single_picture's
# 6 m x 5 m room stands on a 0.3 m slab (models/raised_floor: its top at z = 0.3, as a garage slab stands
# 0.228 m above the ground of a scan), walls 3 m tall on it; the region is on that floor: the front face of a
# 0.6 m x 0.4 m x 0.6 m crate standing on it (the plane y = 1.3, z from 0.3 to 0.9). The virtual camera
# (f = 1000 px) stands 2.5 m in front of the face at its middle height: the required density is its own,
# 0.156-0.160 Mpx/m², a Kinect's within 1.27 m.
# AERIAL ONLY: twin cannot stand a ground robot on a floor above z = 0. Its PlanarJoint (x, y, yaw) is welded
# to the world frame at z = 0 (twin/plant/diagram.py), RobotSpec has no floor height, and the collision check
# lets a floor stand at most 2 cm above z = 0 (twin/plant/clearance.py, FLOOR_TOLERANCE; the mission's map and
# planner treat a 5 cm floor layer, one map voxel): a ground robot here would be inside the slab, never free.
# The drones' z_bounds are world heights, written as in the other scenes, [0.5, 2.8]: a drone's body (a
# 0.3 m sphere, 0.1 m clearance) is free only from 0.7 m up, so the bottom 0.2 m of the box is in the slab's
# clearance. And the crate's face reaches the floor: a level Kinect (0.1 m under the body) sees its bottom
# edge at its density only from 0.6-0.8 m up (pixel_density swept over the face: at 0.6 m from 0.68-1.27 m
# off the face, at 0.8 m from 1.11-1.21 m), so the drone covering it hovers 0.4-0.6 m over the slab.
# What it tests: a scene whose floor is not z = 0, with the region on it; CC must keep the drones out of the
# slab and find the low band over it (one drone, NPDE ~0, two spare).
name: raised_floor
description: "Suite: the room on a slab 0.3 m up, a crate's face on it; aerial only: 3 aerial"
seed: 0
environment:
  models:
    - file: package://twin_models/raised_floor/raised_floor.sdf
virtual_camera:
  camera: {focal: 1000.0, pixel_size: [1.0, 1.0], fov_deg: [20.0, 20.0]}
  pose: {xyz: [0.0, -1.2, 0.6], look_at: [0.0, 1.3, 0.6]}
region:
  density: null  # the virtual camera's own (eq. 2)
  box: [-0.31, 1.28, 0.31, 0.31, 1.31, 0.91]  # the crate's front face, from 1 cm above the raised floor
  samples: 2000
fleet:
  - type: aerial
    count: 3
    camera: {focal: 531.0, pixel_size: [1.0, 1.0], fov_deg: [62.0, 48.0], range: [0.5, 5.0], resolution: [640, 480]}
    camera_height: 0.1
    camera_tilt_deg: 0.0
    clearance: 0.1
    z_bounds: [0.5, 2.8]  # world heights: free from 0.7 m up (the slab's top at 0.3 + 0.3 m sphere + 0.1 m)
    xy_bounds: [[-2.6, -2.1], [2.6, 2.1]]
    starts: [[-1.2, -1.8, 1.0, 90.0], [0.0, -1.8, 1.0, 90.0], [1.2, -1.8, 1.0, 90.0]]
optimiser:
  algorithm: cc
  n: 1
  patience: 100  # paper, 3D: no improvement over 100 iterations
  target_npde: 0.01  # paper, 3D: stop below 1 %
