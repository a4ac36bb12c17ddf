# The real-world experiment of Sec. VII (Fig. 8-9): 4 ground robots must image a car door behind cardboard
# boxes as a virtual camera (f = 6666 px, 60 x 45 deg) just above the central box would. A Kinect (531 px)
# matches that density only at 531/6666 = 0.08 of the virtual camera's distance, so the virtual camera stands
# 10 m from the door (the central box under it, by the south wall): the door then requires 6666²/10² =
# 0.44 Mpx/m², which a Kinect reaches within 0.08 x 10 = 0.80 m, beyond its 0.5 m minimum range.
# At 9 m (0.72 m reach) four robots that keep apart cannot cover the door: CC gets 0.12-0.13 (BUILD_NOTES.md).
# The region is what s_v sees of the door (a box). From 0.6 m a Kinect 0.45 m up sees 0.5 m of height: level
# it covers the door's lower part, tilted up its top.
name: car_door_room
description: "Sec. VII car door behind boxes: virtual camera 10 m away at f = 6666 px, 4 ground robots"
seed: 0
environment:
  models:
    - file: package://twin_models/car_door_room/car_door_room.sdf
virtual_camera:
  camera: {focal: 6666.0, pixel_size: [1.0, 1.0], fov_deg: [60.0, 45.0]}
  pose: {xyz: [0.0, -5.0, 0.75], look_at: [0.0, 5.0, 0.65]}
region:
  density: null  # the virtual camera's own (eq. 2)
  box: [-0.6, 4.9, 0.32, 0.6, 5.0, 1.05]  # the door's face towards the room (above its stand)
  samples: 2000
fleet:  # 4 Create-like robots: two with the Kinect level (the door's lower half), two tilted up 30 deg
  - type: ground
    count: 2
    camera: {focal: 531.0, pixel_size: [1.0, 1.0], fov_deg: [62.0, 48.0], range: [0.5, 5.0], resolution: [640, 480]}
    camera_height: 0.45
    camera_tilt_deg: 0.0
    xy_bounds: [[-3.8, -5.3], [3.8, 5.3]]
    starts: [[-1.5, -3.5, 90.0], [-0.5, -3.5, 90.0]]
  - type: ground
    count: 2
    camera: {focal: 531.0, pixel_size: [1.0, 1.0], fov_deg: [62.0, 48.0], range: [0.5, 5.0], resolution: [640, 480]}
    camera_height: 0.45
    camera_tilt_deg: 30.0
    xy_bounds: [[-3.8, -5.3], [3.8, 5.3]]
    starts: [[0.5, -3.5, 90.0], [1.5, -3.5, 90.0]]
optimiser:
  algorithm: cc
  n: 1
  patience: 100
  target_npde: 0.01
mission:
  # 10 cm between robot bodies (the default is 15 cm): four robots stand side by side in front of a 1 m door,
  # and with 15 cm CC gets 0.06-0.12 on the known map instead of 0.03-0.05 (BUILD_NOTES.md)
  robot_margin: 0.1
