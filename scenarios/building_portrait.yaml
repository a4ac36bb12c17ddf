# The damaged building of Sec. VI-B (Fig. 5-6, Table II): a 0.5 m square column, 3 m tall and leaning 4 deg,
# props up a broken ceiling slab among rubble. The region is what the virtual camera sees inside a box around
# the column, at 0.5 Mpx/m² on every surface; a Kinect reaches that only within sqrt(531²/0.5e6) = 0.75 m of a
# surface (and no closer than its 0.5 m minimum range). 4 ground + 4 aerial robots.
# The Kinects are mounted in portrait (camera_roll_deg: 90): the column is tall and 0.5 m wide, so a landscape
# footprint wastes its width beside the column; two of the ground Kinects look up 40 deg to reach above the
# bottom band. The box stops 10 cm under the slab: the column is the region, not the ceiling.
# (Level landscape Kinects and a box up to the slab: CC 0.40, see BUILD_NOTES.md.)
# A variant of scenarios/building.yaml, which has the paper's mount (level landscape Kinects, the box up to the
# slab): this is the mount the building had from issue 4 to issue 15 and on which its optimiser was tuned (the
# islands, the polish, the fill and the re-seat of BUILD_NOTES.md, sessions 5-9, since deleted or replaced).
# Here with the defaults every scenario has.
name: building_portrait
description: "Sec. VI-B building, portrait Kinects (2 ground tilted 40 deg), box under the slab; 4 ground + 4 aerial"
seed: 0
environment:
  models:
    - file: package://twin_models/building/building.sdf
virtual_camera:  # across a corner of the column, seeing two of its faces
  camera: {focal: 1000.0, pixel_size: [1.0, 1.0], fov_deg: [50.0, 60.0]}
  pose: {xyz: [-1.6, -2.2, 1.6], look_at: [1.0, 0.4, 1.4]}
region:
  density: 500000.0  # px/m²
  box: [0.6, -0.1, 0.03, 1.4, 0.9, 2.9]  # m, around the column (above the floor, under the slab)
  samples: 2000
fleet:
  - type: ground
    count: 2
    camera: {focal: 531.0, pixel_size: [1.0, 1.0], fov_deg: [62.0, 48.0], range: [0.5, 5.0], resolution: [640, 480]}
    camera_height: 0.45
    camera_tilt_deg: 0.0
    camera_roll_deg: 90.0
    xy_bounds: [[-4.8, -3.8], [4.8, 3.8]]
    starts: [[-4.0, -3.2, 90.0], [-3.0, -3.2, 90.0]]
  - type: ground
    count: 2
    camera: {focal: 531.0, pixel_size: [1.0, 1.0], fov_deg: [62.0, 48.0], range: [0.5, 5.0], resolution: [640, 480]}
    camera_height: 0.45
    camera_tilt_deg: 40.0
    camera_roll_deg: 90.0
    xy_bounds: [[-4.8, -3.8], [4.8, 3.8]]
    starts: [[-2.0, -3.2, 90.0], [-1.0, -3.2, 90.0]]
  - type: aerial
    count: 4
    camera: {focal: 531.0, pixel_size: [1.0, 1.0], fov_deg: [62.0, 48.0], range: [0.5, 5.0], resolution: [640, 480]}
    camera_height: 0.1
    camera_roll_deg: 90.0
    z_bounds: [0.5, 2.7]
    xy_bounds: [[-4.8, -3.8], [4.8, 3.8]]
    starts: [[2.4, -3.2, 1.0, 90.0], [3.4, -3.2, 1.0, 90.0], [4.4, -3.2, 1.0, 90.0], [2.4, -2.2, 1.0, 90.0]]
optimiser:
  algorithm: cc
  n: 1
  patience: 100  # paper, 3D: no improvement over 100 iterations
  target_npde: 0.01  # paper, 3D: stop below 1 %
mission:
  # 10 cm between robot bodies (the default is 15 cm): eight robots crowd two 0.5 m faces of the column; on the
  # known map CC gets 0.15-0.19 with 10 cm and 0.19-0.20 with 15 cm (seeds 0-2, BUILD_NOTES.md)
  robot_margin: 0.1
