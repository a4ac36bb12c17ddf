"""Collision-free motion of the robots through an occupancy map, and keeping them apart from each other.

- `collision`: `MapWorld` (the map's voxels merged into boxes and the standing robots, one coal broad-phase
  tree per robot kind; the robot's own shape grown by its clearance), `grown_robot`, `merge_voxels`,
  `close_voxels`, `drop_isolated_voxels`, `voxel_boxes`.
- `planner`: `plan_path` (PRM on `MapWorld`'s check + Dijkstra + shortcutting), `PlanningStats`, and
  `lattice_path`, the ground robots' resolution-complete fallback when the roadmap finds nothing.
- `trajectory`: `trapezoid_trajectory` (turn in place, then a trapezoidal speed profile on each segment, as one
  Drake PiecewisePolynomial), `Trajectory` (clamped q(t), delays), `trapezoid_profile`, `wrap_angle`,
  `braking_trajectory` (braking along a path at a_max).
- `deconflict`: `robot_distance(s)` between the robots' shapes, `prioritised_schedule` (start delays in
  priority order), `min_separation`.
- `tracking`: `SimulatedFleet` (one Drake Simulator over the diagram, whose `plant/fleet_control.py` tracks
  every robot's plan).
"""
