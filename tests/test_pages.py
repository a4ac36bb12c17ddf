"""The saved pages open on the scene (issue 17, item 3): scene.html rendered in headless Chromium shows the
region's samples. Chromium is Debian's `chromium` package, which `make setup` installs where it can."""
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SIZE = (800, 600)


def chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:  # never skipped: a page test that cannot run is a failure the user must see
        pytest.fail("chromium is not installed: `make setup` installs Debian's package where it may "
                    "(`apt-get install chromium` as root); install it to run the page tests")
    return exe


def screenshot(html: Path, png: Path) -> np.ndarray:
    """The page as headless Chromium draws it (WebGL on SwiftShader, no GPU), as (H, W, 3) uint8."""
    import matplotlib.image
    subprocess.run([chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
                    "--use-angle=swiftshader", f"--window-size={SIZE[0]},{SIZE[1]}", "--virtual-time-budget=15000",
                    "--hide-scrollbars", f"--screenshot={png}", html.resolve().as_uri()],
                   check=True, capture_output=True, timeout=120)
    return (matplotlib.image.imread(png)[..., :3] * 255).astype(np.uint8)


def test_scene_html_opens_on_the_region_and_its_samples_are_on_screen(tmp_path):
    from twin.commands import _start_meshcat
    from twin.outputs3d import write_pictures
    from twin.pipeline3d import build_problem3d
    from twin.placement.result import PlacedSensor
    from twin.plant.view import TwinView
    from twin.scenario import load_scenario
    meshcat = _start_meshcat(False, 0)  # as `twin run` makes it for the pages: the room, the fleet, the samples
    problem = build_problem3d(load_scenario(ROOT / "scenarios/warehouse.yaml",
                                            override_text="{region: {samples: 600}}"), seed=0, meshcat=meshcat)
    view = TwinView(problem, meshcat)
    aerial = next(t for t in problem.types if t.kind == "aerial")
    sensors = [PlacedSensor(aerial, np.array([1.5, 2.0, 1.6, np.pi / 4]))]  # one drone before the pallets
    write_pictures(problem, sensors, {"aerial_0": sensors[0]}, 0.5, tmp_path, view=view, robots_in_coverage=True)
    with_samples = screenshot(tmp_path / "scene.html", tmp_path / "a.png")
    meshcat.SetProperty("/twin/samples", "visible", False)
    (tmp_path / "bare.html").write_text(meshcat.StaticHtml())
    without = screenshot(tmp_path / "bare.html", tmp_path / "b.png")
    changed = np.any(np.abs(with_samples.astype(int) - without.astype(int)) > 40, axis=2)
    ys, xs = np.nonzero(changed)
    # the samples are what changes: 600 points of 2.5 cm, 1-2 px each some 6 m off, many of them (at least one
    # in twelve) about the middle of the page (the eye looks at the region's centre), not behind a shelf or wall;
    # the page's default camera shows them at the edge, in part (a test of this test, run by hand)
    assert changed.sum() > 50, changed.sum()
    assert abs(xs.mean() / SIZE[0] - 0.5) < 0.15 and abs(ys.mean() / SIZE[1] - 0.5) < 0.15, (xs.mean(), ys.mean())
