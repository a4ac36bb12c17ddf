"""Collision-free motion of the robots through an occupancy map, and keeping them apart from each other.

- `planner`: `MapWorld` (map voxels merged into Drake boxes; one SceneGraphCollisionChecker per robot kind),
  `plan_path` (PRM on the checker + Dijkstra + shortcutting), `PlanningStats`, `merge_voxels`, `close_voxels`,
  `drop_isolated_voxels`, `voxel_boxes`.
- `trajectory`: `trapezoid_trajectory` (turn in place, then a trapezoidal speed profile on each segment, as one
  Drake PiecewisePolynomial), `Trajectory` (clamped q(t), delays), `trapezoid_profile`, `wrap_angle`.
- `deconflict`: `robot_distance(s)` between the robots' shapes, `prioritised_schedule` (start delays in
  priority order), `min_separation`.
- `planner.lattice_path`: the ground robots' resolution-complete fallback when the roadmap finds nothing;
  `trajectory.braking_trajectory`: braking along a path at a_max.
- `tracking`: `FleetController` (computed-torque tracking of every robot's joints) and `SimulatedFleet` (one
  Drake Simulator over the diagram).
"""
