# The damaged building of Sec. VI-B (Fig. 5-6, Table II): a 0.5 m square column, 3 m tall and leaning 4 deg,
# props up a broken ceiling slab among rubble. The region is what the virtual camera sees inside a box around
# the column, at 0.5 Mpx/m² on every surface; a Kinect reaches that only within sqrt(531²/0.5e6) = 0.75 m of a
# surface (and no closer than its 0.5 m minimum range). 4 ground + 4 aerial robots.
# The paper's mount (Sec. VI-B): every Kinect level and in landscape (camera_tilt_deg 0, camera_roll_deg 0),
# and the region all that the virtual camera sees in the box around the column, up to the slab (its underside,
# at z = 3.0, is in the box). On this mount plain CC got 0.40 (docs/results.md, "Table II", building as it
# was", before the islands, the polish and the re-seat): level ground Kinects reach only the column's bottom
# band. The mount that brought CC to ~0.1 (portrait Kinects, two ground Kinects tilted up 40 deg, the box cut
# 10 cm under the slab) is scenarios/building_portrait.yaml. The optimiser below is the 3D default, as in every
# scenario.
name: building
description: "Sec. VI-B damaged building: leaning column in a bounding box, 0.5 Mpx/m², 4 ground + 4 aerial"
seed: 0
environment:
  models:
    - file: package://twin_models/building/building.sdf
virtual_camera:  # across a corner of the column, seeing two of its faces
  camera: {focal: 1000.0, pixel_size: [1.0, 1.0], fov_deg: [50.0, 60.0]}
  pose: {xyz: [-1.6, -2.2, 1.6], look_at: [1.0, 0.4, 1.4]}
region:
  density: 500000.0  # px/m²
  box: [0.6, -0.1, 0.03, 1.4, 0.9, 3.0]  # m, around the column (above the floor, up to the slab)
  samples: 2000
fleet:
  - type: ground
    count: 4
    camera: {focal: 531.0, pixel_size: [1.0, 1.0], fov_deg: [62.0, 48.0], range: [0.5, 5.0], resolution: [640, 480]}
    camera_height: 0.45
    camera_tilt_deg: 0.0  # level, as in the paper
    camera_roll_deg: 0.0  # landscape
    xy_bounds: [[-4.8, -3.8], [4.8, 3.8]]
    starts: [[-4.0, -3.2, 90.0], [-3.0, -3.2, 90.0], [-2.0, -3.2, 90.0], [-1.0, -3.2, 90.0]]
  - type: aerial
    count: 4
    camera: {focal: 531.0, pixel_size: [1.0, 1.0], fov_deg: [62.0, 48.0], range: [0.5, 5.0], resolution: [640, 480]}
    camera_height: 0.1
    camera_tilt_deg: 0.0
    camera_roll_deg: 0.0
    z_bounds: [0.5, 2.7]
    xy_bounds: [[-4.8, -3.8], [4.8, 3.8]]
    starts: [[2.4, -3.2, 1.0, 90.0], [3.4, -3.2, 1.0, 90.0], [4.4, -3.2, 1.0, 90.0], [2.4, -2.2, 1.0, 90.0]]
optimiser:  # the 3D defaults (twin/scenario.py): the paper's patience and 1 % target, the refinement step on
  algorithm: cc
  n: 1
  patience: 100
  target_npde: 0.01
mission:
  # 10 cm between robot bodies (the default is 15 cm): eight robots crowd two 0.5 m faces of the column; on the
  # known map CC gets 0.15-0.19 with 10 cm and 0.19-0.20 with 15 cm (seeds 0-2, BUILD_NOTES.md; measured on
  # the portrait mount, building_portrait.yaml)
  robot_margin: 0.1
