"""What a closed-loop run leaves: result.json, map.bt, the pictures, scene.html and replay.html, and the live map."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def draw_map_view(meshcat, occ_map, classes, npde_map: float, frusta) -> None:
    """Meshcat: the map's voxels (inside the region coloured as in Fig. 6 by `classes`, (sample points, class),
    others grey), the cameras' `frusta` ((camera, X_WC) pairs) and the NPDE on the map."""
    from ..plant.view import COLOURS, GREY, draw_frusta, draw_map, show_npde
    centres = occ_map.occupied_centers()
    rgb = np.tile(GREY, (len(centres), 1))
    if classes is not None and len(centres):
        res = occ_map.resolution
        index = {tuple(k): i for i, k in enumerate(np.floor(centres / res).astype(int))}
        points, cls = classes
        for c in (2, 1, 0):  # a voxel with any unseen sample shows red
            for key in map(tuple, np.floor(points[cls == c] / res).astype(int)):
                i = index.get(key)
                if i is not None:
                    rgb[i] = np.array(COLOURS[c]) / 255.0
    draw_map(meshcat, centres, occ_map.resolution, rgb)
    draw_frusta(meshcat, frusta)
    show_npde(meshcat, npde_map)


def map_classes(evaluator, region, sensors) -> tuple[tuple, float]:
    """((sample points, Fig. 6 class), NPDE) of `sensors` (PlacedSensor) on a map's region and evaluator: what
    `draw_map_view` colours and prints."""
    from ..figures import coverage_classes
    densities = [evaluator.density(s.as_sensor()) for s in sensors]
    combined = evaluator.combined(densities) if densities else np.zeros(region.size)
    npde = evaluator.npde_of_densities(densities) if densities else 1.0
    return (region.points_W, coverage_classes(region.required, combined)), npde


def replay_html(visualizer, meshcat) -> str | None:
    """Meshcat's static page of the whole mission (replay.html), when there is a Meshcat."""
    if visualizer is None:
        return None
    visualizer.StopRecording()
    visualizer.PublishRecording()
    return meshcat.StaticHtml()


def write_mission_outputs(mission, out) -> dict:
    """result.json, map.bt, coverage.png and views/ (on the true geometry, the robots where they stand),
    scene.html (the final state) and replay.html (the whole mission), keeping whatever is already written."""
    from ..pipeline import write_json
    from ..outputs3d import write_pictures
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rec = mission.record()
    mission.map.write(out / "map.bt")
    write_json(out / "result.json", rec)
    _, placed = mission.achieved()
    view = None
    if mission.meshcat is not None:
        from ..plant.view import TwinView
        view = TwinView(mission.problem, mission.meshcat)
        mission.draw_map_view()  # the final map, coloured, in scene.html and replay.html
    write_pictures(mission.problem, [s for _, s in placed], dict(placed), rec["npde"], out, view=view,
                   robots_in_coverage=True, poses={r.name: r.q for r in mission.robots})
    html = replay_html(mission.visualizer, mission.meshcat)
    if html:
        (out / "replay.html").write_text(html)
    return rec
