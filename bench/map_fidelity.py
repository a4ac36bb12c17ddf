"""How well a saved map's region samples match the true scene (BUILD_NOTES.md, "Perception and map").

    python bench/map_fidelity.py SCENARIO MAP.bt

Casts the virtual camera's ray through each map sample at the true scene and prints the fraction of samples on
a true surface (hit within 5 cm), the depth error and the normal error against the true triangles'.
"""
import sys

import numpy as np

from twin.mission import Mission
from twin.perception.octomap_map import OccupancyMap
from twin.pipeline3d import build_problem3d
from twin.placement.visibility import cast_rays, ray_scene
from twin.scenario import load_scenario


def main(scenario_path: str, bt: str) -> None:
    problem = build_problem3d(load_scenario(scenario_path), seed=0, file=scenario_path)
    region = Mission(problem, seed=0, initial_map=OccupancyMap.read(bt)).map_problem().region
    p_WS, n_W = region.points_W, region.normals_W
    p_WV = problem.X_WV[:3, 3]
    d = p_WS - p_WV
    L = np.linalg.norm(d, axis=1)
    d /= L[:, None]
    t, _, n_true = cast_rays(ray_scene(problem.V, problem.F), np.repeat(p_WV[None], len(d), 0), d)
    n_true /= np.linalg.norm(n_true, axis=1)[:, None]
    n_true *= np.sign(np.sum(n_true * -d, axis=1))[:, None]
    same = np.abs(L - t) < 0.05
    angle = np.degrees(np.arccos(np.clip(np.sum(n_true * n_W, axis=1), -1, 1)))[same]
    print(f"samples on a true surface: {same.mean():.3f} of {len(d)}")
    print(f"depth error (map - true), m: mean {np.mean((L - t)[same]):+.4f}, 90th percentile |.| "
          f"{np.percentile(np.abs(L - t)[same], 90):.4f}")
    print(f"normal error, deg: mean {angle.mean():.1f}, median {np.median(angle):.1f}, "
          f"90th percentile {np.percentile(angle, 90):.1f}")


if __name__ == "__main__":
    main(*sys.argv[1:3])
