# A real scene nobody here authored: the collapsed industrial building of osrf/gazebo_models by Nate Koenig
# (CC BY 3.0: models/collapsed_industrial/LICENSE.txt, kept beside the mesh, gives the attribution it needs),
# flattened to one OBJ without normals, 23 x 20 x 24 m, leaning about 5 deg. The second paper-like damaged
# building, beside scenarios/building.yaml, but not ours: its column C1 (ROI 1 of summary.txt) stands in the
# intact bay, x in [-5.5, 0.5], y in [-1.9, 3.8], clear up to 5.4-7 m west of x = -2 (rubble east of it).
# The mesh has no ground plane (Gazebo adds one at z = 0; rubble and column bases go down to z = -0.38), so a
# floor box with its top at z = 0 is added here.
# Region: what the virtual camera sees of the column, inside ROI 1's box, from its suggested camera (summary.txt:
# position, look-at, hfov 70 deg; a 4:3 camera, so vfov = 2 atan(3/4 tan 35 deg) = 55.41 deg; f = 1000 px, as
# the other scenes' virtual cameras: a 1400 x 1050 image). The box starts 3 cm above the floor (ROI 1's box
# starts at z = 0, where the added floor would be region too): the column is the region, not the floor.
# Density: the virtual camera's own. It stands 3.8-4.6 m from the column's two faces it sees, so the required
# density is 1000²/4.2² = 0.057 Mpx/m² or less, which a Kinect (f = 531 px) reaches within 531/1000 x 4.2 =
# 2.2 m, well beyond its 0.5 m minimum range: reachable, no need to set a density. A level ground Kinect at
# 0.45 m sees up to about 1.4 m of the 3.1 m column from there; the aerial robots take the rest.
name: collapsed_industrial
description: "Real scene: collapsed industrial building (Gazebo), leaning column C1; 3 ground + 3 aerial"
seed: 0
environment:
  models:
    - file: package://twin_models/collapsed_industrial/env.obj
      name: collapsed_industrial
      rgba: [0.66, 0.64, 0.6, 1.0]
  boxes:
    - name: floor  # the ground plane the mesh lacks: top face at z = 0, under the whole mesh
      size: [24.0, 21.0, 0.1]
      xyz: [0.8, 1.0, -0.05]
      rgba: [0.45, 0.43, 0.4, 1.0]
virtual_camera:
  camera: {focal: 1000.0, pixel_size: [1.0, 1.0], fov_deg: [70.0, 55.41]}
  pose: {xyz: [-5.6, 3.0, 2.5], look_at: [-3.45, -0.6, 2.0]}
region:
  density: null  # the virtual camera's own (eq. 2): reachable by a Kinect, see above
  box: [-3.88, -1.05, 0.03, -3.02, -0.18, 4.0]  # ROI 1 of summary.txt, from 3 cm above the floor
  samples: 2000
fleet:  # in the clear west part of the bay (the rubble east of x = -2 is outside the boxes)
  - type: ground
    count: 3
    camera: {focal: 531.0, pixel_size: [1.0, 1.0], fov_deg: [62.0, 48.0], range: [0.5, 5.0], resolution: [640, 480]}
    camera_height: 0.45
    camera_tilt_deg: 0.0
    clearance: 0.1
    xy_bounds: [[-5.2, -1.5], [-2.0, 3.4]]
    starts: [[-4.9, 1.6, -60.0], [-4.9, 0.8, -60.0], [-4.9, 0.0, -30.0]]
  - type: aerial
    count: 3
    camera: {focal: 531.0, pixel_size: [1.0, 1.0], fov_deg: [62.0, 48.0], range: [0.5, 5.0], resolution: [640, 480]}
    camera_height: 0.1
    camera_tilt_deg: 0.0
    clearance: 0.1
    z_bounds: [0.5, 4.5]
    xy_bounds: [[-5.2, -1.5], [-2.0, 3.4]]
    starts: [[-4.2, 1.6, 1.0, -60.0], [-2.6, 1.6, 1.0, -120.0], [-2.6, 0.6, 1.0, -150.0]]
optimiser:
  algorithm: cc
  n: 1
  patience: 100  # paper, 3D: no improvement over 100 iterations
  target_npde: 0.01  # paper, 3D: stop below 1 %
