"""Meshcat: the twin as a user sees it, live or as a static page.

The diagram's MeshcatVisualizer draws the environment and the robots at their poses; `TwinView` adds every
camera's frustum, the virtual camera's frustum and the region's samples coloured as in Fig. 6. Meshcat binds
localhost unless the caller asks for another host.
"""
from __future__ import annotations

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams, Rgba
from pydrake.perception import BaseField, Fields, PointCloud

from .diagram import pose_robots

COLOURS = {0: (214, 39, 40), 1: (230, 195, 0), 2: (44, 160, 44)}  # not seen, lower density, reached


def start_meshcat(port: int = 7000, host: str = "localhost") -> Meshcat:
    """A Meshcat server on host:port (port 0 = any free port)."""
    return Meshcat(MeshcatParams(host=host, port=port))


def connection_help(meshcat: Meshcat) -> str:
    port = meshcat.port()
    return (f"Meshcat: {meshcat.web_url()}\n"
            f"  from another machine: ssh -L {port}:localhost:{port} <this-host>  then open http://localhost:{port}")


def frustum_segments(camera, X_WC: np.ndarray, depth: float) -> tuple[np.ndarray, np.ndarray]:
    """(3, 8) starts and ends of the lines of a camera's viewing pyramid cut at `depth` (m)."""
    tx, ty = camera.tan_half_fov
    corners_C = np.array([[-tx, -ty, 1.0], [tx, -ty, 1.0], [tx, ty, 1.0], [-tx, ty, 1.0]]) * depth
    c_W = corners_C @ X_WC[:3, :3].T + X_WC[:3, 3]
    apex = np.repeat(X_WC[:3, 3][None], 4, axis=0)
    return np.hstack([apex.T, c_W.T]), np.hstack([c_W.T, np.roll(c_W, -1, axis=0).T])


class TwinView:
    """Draws a Problem3D's state into Meshcat; call `update(poses, sensors)` whenever it changes."""

    def __init__(self, problem, meshcat: Meshcat):
        self.problem, self.meshcat = problem, meshcat
        self.context = problem.twin.diagram.CreateDefaultContext()
        for v in problem.viewers:  # each virtual camera's pyramid, named after it
            start, end = frustum_segments(v.camera, v.X_WV, 1.0)
            path = "/twin/virtual_camera" + ("" if len(problem.viewers) == 1 else f"/{v.name}")
            meshcat.SetLineSegments(path, start, end, 2.0, Rgba(0.6, 0.1, 0.9, 1.0))

    def update(self, poses: dict, sensors, *, npde: float | None = None) -> None:
        twin = self.problem.twin
        pose_robots(twin, self.context, poses)
        twin.diagram.ForcedPublish(self.context)
        self.meshcat.Delete("/twin/frusta")
        for s in sensors:
            start, end = frustum_segments(s.sensor_type.camera, s.X_WC, 0.6)
            name = f"/twin/frusta/{id(s)}"
            self.meshcat.SetLineSegments(name, start, end, 1.5, Rgba(0.1, 0.4, 0.9, 1.0))
        ev = self.problem.evaluator
        densities = [ev.density(s.as_sensor()) for s in sensors]
        combined = ev.combined(densities) if densities else np.zeros(ev.region.size)
        from ..figures import coverage_classes
        cls = coverage_classes(ev.region.required, combined)
        cloud = PointCloud(ev.region.size, Fields(BaseField.kXYZs | BaseField.kRGBs))
        cloud.mutable_xyzs()[:] = ev.region.points_W.T.astype(np.float32)
        cloud.mutable_rgbs()[:] = np.array([COLOURS[int(c)] for c in cls], np.uint8).T
        self.meshcat.SetObject("/twin/samples", cloud, point_size=0.025)
        if npde is not None:  # shown in Meshcat's control panel
            show_npde(self.meshcat, npde)


GREY = (0.62, 0.62, 0.62)


def voxel_mesh(centres: np.ndarray, size: float) -> tuple[np.ndarray, np.ndarray]:
    """Cubes of edge `size` at `centres` (K, 3): vertices (8K, 3) and triangles (12K, 3), one colour per cube
    (cubes share no vertices)."""
    from .geometry import box_triangles
    V0, F0 = box_triangles((size, size, size))
    K = len(centres)
    V = (centres[:, None, :] + V0[None]).reshape(-1, 3)
    F = (F0[None] + 8 * np.arange(K)[:, None, None]).reshape(-1, 3)
    return V, F


def draw_map(meshcat: Meshcat, centres: np.ndarray, size: float, rgb: np.ndarray, path: str = "/twin/map") -> None:
    """The map's occupied voxels as one triangle mesh (one object: thousands of voxels stay fast), rgb (K, 3)
    in [0, 1] per voxel."""
    if not len(centres):
        meshcat.Delete(path)
        return
    V, F = voxel_mesh(np.asarray(centres, float), size * 0.98)
    colours = np.repeat(np.asarray(rgb, float), 8, axis=0)
    meshcat.SetTriangleColorMesh(path, V.T, F.T, colours.T)


def draw_frusta(meshcat: Meshcat, cameras: list, path: str = "/twin/frusta", depth: float = 0.6) -> None:
    """[(camera, X_WC), ...] as viewing pyramids."""
    meshcat.Delete(path)
    for k, (camera, X_WC) in enumerate(cameras):
        start, end = frustum_segments(camera, X_WC, depth)
        meshcat.SetLineSegments(f"{path}/{k}", start, end, 1.5, Rgba(0.1, 0.4, 0.9, 1.0))


def show_npde(meshcat: Meshcat, value: float, name: str = "NPDE") -> None:
    """The current NPDE in Meshcat's control panel."""
    try:
        meshcat.SetSliderValue(name, float(value))
    except Exception:  # the slider does not exist yet (pydrake raises for an unknown control)
        meshcat.AddSlider(name, 0.0, 1.0, 1e-4, float(value))
