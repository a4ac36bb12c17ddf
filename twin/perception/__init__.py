"""Perception for the unknown environment (issue 4): Kinect depth images -> point clouds -> an OctoMap.

- `noise`: Kinect depth noise: `kinect_axial_sigma` (Nguyen, Izadi & Lovell 2012), `disparity_step_depth` and
  `kinect_disparity_quantise` (Khoshelham & Elberink 2012), `kinect_depth_noise` for a whole depth image,
  `clip_to_range` (Drake's 0 / inf markers).
- `cloud`: `depth_to_points_C` (pinhole back-projection in Drake's camera frame), `points_to_world`,
  `voxel_downsample`, and their composition `depth_image_to_cloud_W` (optionally noising only the pixels it
  uses).
- `octomap_map`: `OccupancyMap`, an octomap-python OcTree with ray insertion of clouds, the beam end points'
  moments per voxel, voxel sets at the map's resolution, per-point state, .bt files.
- `map_surface`: `MapSurface`, mixed into `OccupancyMap`: exposed voxel faces as triangles for ray casting,
  samples on the planes the end points show, surface normals. `voxel_keys`: packed integer voxel keys.
- `lidar`: `planar_scan_W`, the ground robots' planar laser range finder (ray cast against the true scene).
- `quality`: `voxelise_triangles` of the true geometry and `map_quality` (precision / recall of the map).
"""
from .cloud import depth_image_to_cloud_W, depth_to_points_C, points_to_world, voxel_downsample
from .noise import (clip_to_range, disparity_step_depth, kinect_axial_sigma, kinect_depth_noise,
                    kinect_disparity_quantise)
from .lidar import planar_scan_W
from .octomap_map import OccupancyMap
from .quality import map_quality, voxelise_triangles

__all__ = ["OccupancyMap", "clip_to_range", "depth_image_to_cloud_W", "depth_to_points_C",
           "disparity_step_depth", "kinect_axial_sigma", "kinect_depth_noise", "kinect_disparity_quantise",
           "map_quality", "planar_scan_W", "points_to_world", "voxel_downsample", "voxelise_triangles"]
