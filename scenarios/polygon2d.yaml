# The two-dimensional target of Sec. VI-A (Fig. 2-4, Table I): downward cameras over a nonconvex polygon.
# The paper's polygon is not published; this one has 12 vertices, three concavities and 7.99 m², so that the
# lower bound ceil(A / A_1(d)) on the number of cameras is 2 / 4 / 7 at 0.15 / 0.3 / 0.5 Mpx/m²
# (A_1 = 4.37 / 2.18 / 1.31 m², the best single camera's coverage with the model's off-axis fall-off).
name: polygon2d
description: "Sec. VI-A: cameras f = 10 mm, u = v = 10 um, 40 x 70 deg, s = [x, y, z, theta] over a floor polygon"
seed: 0
region:
  vertices:  # metres, counter-clockwise
    - [0.00, 0.00]
    - [1.69, 0.00]
    - [2.01, 0.74]
    - [2.75, 0.21]
    - [3.81, 0.64]
    - [3.50, 1.69]
    - [2.54, 1.59]
    - [2.86, 2.75]
    - [1.69, 3.18]
    - [1.27, 2.12]
    - [0.32, 2.54]
    - [-0.21, 1.27]
  density: 300000.0  # px/m² (0.3 Mpx/m²)
  samples: 2000
sensors:
  camera:
    focal: 0.010  # m
    pixel_size: [10.0e-6, 10.0e-6]  # m
    fov_deg: [40.0, 70.0]
  z_bounds: [0.1, 3.0]  # m
  z_init: [0.3, 0.4]  # m, as in the paper
  max_count: 64
optimiser:  # the paper's 2D Alg. 1 parameters are the defaults (twin/scenario.py, OptimiserSpec)
  algorithm: cc
  n: 1  # CC starts from one species and finds the number itself
  patience: 50  # iterations without improvement of the best (paper, 2D)
  target_npde: 0.01  # what is asked for, as in every 3D scenario: among layouts that meet it, fewer cameras win
