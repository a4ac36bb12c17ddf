"""The `twin` command: parses arguments and calls the command (commands.py); nothing else happens here."""
from __future__ import annotations

import argparse
import sys

from .commands import cmd_check, cmd_evaluate, cmd_experiment, cmd_init, cmd_run
from .typed_yaml import ConfigError


def seed_arg(text: str) -> int:
    """--seed: an integer >= 0 (numpy's seeds)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def _positive_int(text: str) -> int:
    v = int(text)
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {v}")
    return v


def _densities(text: str) -> str:
    try:
        values = [float(d) for d in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers in Mpx/m², got {text!r}") from None
    if not values or any(v <= 0 for v in values):
        raise argparse.ArgumentTypeError("densities must be > 0")
    return text


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="twin", description="Place mobile camera robots so that a region is seen "
                                "at a required pixel density (De Rainville et al.).")
    sub = p.add_subparsers(dest="command", required=True)

    def scenario_args(sp):
        sp.add_argument("scenario", help="scenario YAML file")
        sp.add_argument("--scenario-text", metavar="YAML", default=None,
                        help='YAML merged on top of the file, e.g. "{region: {density: 150000}}"')

    sp = sub.add_parser("check", help="validate a scenario completely without running it: every problem at once, "
                        "then the part of the region the virtual camera sees, the floor and the fleet's bound")
    scenario_args(sp)
    sp.add_argument("--no-bound", dest="bound", action="store_false",
                    help="skip the fleet's bound (the best NPDE it can reach; 5-40 s on the shipped scenes)")
    sp.add_argument("--bound-candidates", type=_positive_int, default=500,
                    help="candidate poses per robot type of the bound (500)")
    sp.add_argument("--free-space", metavar="PNG", help="draw where each robot type fits, seen from above")
    sp.set_defaults(fn=cmd_check)

    sp = sub.add_parser("init", help="write a checked scenario from a scene's meshes and a view: the floor found "
                        "(and the scene moved to z = 0), the region from what the view sees, bounds and starts from "
                        "the free space, each value commented")
    sp.add_argument("meshes", nargs="+", metavar="MESH", help="the scene's files (OBJ, glTF, SDF or URDF)")
    sp.add_argument("--view-from", nargs=3, type=float, required=True, metavar=("X", "Y", "Z"),
                    help="the virtual camera's position, m, in the meshes' frame")
    sp.add_argument("--view-at", nargs=3, type=float, required=True, metavar=("X", "Y", "Z"),
                    help="the point it looks at, m, in the meshes' frame")
    sp.add_argument("--hfov", type=float, default=60.0, metavar="DEG", help="its horizontal field of view (60)")
    sp.add_argument("--resolution", nargs=2, type=_positive_int, default=[1280, 960], metavar=("W", "H"),
                    help="its image, px (1280 960): with --hfov, its focal length and so the density asked for")
    sp.add_argument("--fleet", default="museum", help="preset fleet: museum or building (4 ground + 4 aerial), "
                    "car_door (4 ground, two tilted 30 deg); default museum")
    sp.add_argument("--out", required=True, metavar="FILE.yaml", help="the scenario to write")
    sp.add_argument("--force", action="store_true", help="replace --out if it exists")
    sp.set_defaults(fn=cmd_init)

    sp = sub.add_parser("run", help="optimise a layout (3D: and run the mission) and write DIR/result.json with "
                        "its pictures: layout.png (2D); coverage.png, views/ and scene.html (3D), map.bt and "
                        "replay.html (unknown map)")
    scenario_args(sp)
    sp.add_argument("--out", required=True, metavar="DIR", help="run folder to write")
    sp.add_argument("--seed", type=seed_arg, default=None, help="random seed (default: the scenario's)")
    sp.add_argument("--algorithm", choices=("cc", "glob", "dgc", "greedy"), default=None,
                    help="override the scenario's optimiser (3D: cc or glob)")
    sp.add_argument("--map", default="unknown", metavar="unknown|known|PATH.bt",
                    help="3D: the environment the optimiser sees: 'unknown' (default: the robots map it with "
                         "their depth cameras while they move), 'known' (the true geometry) or an OctoMap .bt "
                         "saved by an earlier run (the paper's pre-loaded condition)")
    sp.add_argument("--fail", action="append", default=[], metavar="ROBOT@T",
                    help="3D mission: robot ROBOT stops and its sensor goes dark at sim time T s (repeatable)")
    sp.add_argument("--visibility", choices=("embree", "render"), default="embree",
                    help="3D: visibility backend: Embree rays (default) or Drake's RenderDepthImage")
    mc = sp.add_mutually_exclusive_group()
    mc.add_argument("--meshcat", action="store_true", help="3D: show the run live in Meshcat (localhost)")
    mc.add_argument("--no-meshcat", dest="meshcat", action="store_false", help="3D: no live Meshcat (default)")
    sp.add_argument("--meshcat-port", type=int, default=7000, help="3D: Meshcat port (0 = any free port)")
    sp.add_argument("--quiet", action="store_true",
                    help="print nothing on success (warnings, e.g. a missed target, still go to stderr)")
    sp.set_defaults(fn=cmd_run)

    sp = sub.add_parser("evaluate", help="score a given layout: NPDE, contributions and a picture")
    scenario_args(sp)
    sp.add_argument("--layout", required=True, metavar="FILE",
                    help="YAML with sensors: [{x, y, z, theta_deg}, ...] (3D: [{robot, x, y, (z,) yaw_deg}]), "
                         "or a result.json")
    sp.add_argument("--out", required=True, metavar="DIR", help="folder to write")
    sp.add_argument("--seed", type=seed_arg, default=None, help="seed of the region's samples (default: scenario's)")
    sp.set_defaults(fn=cmd_evaluate)

    sp = sub.add_parser("experiment", help="the paper's experiments (fig3, table1, table2, table3) and the "
                        "robustness suite (suite: every scenario of a folder)")
    sp.add_argument("which", choices=("fig3", "table1", "table2", "table3", "suite"),
                    help="fig3 / table1: Sec. VI-A; table2 (building) / table3 (museum): Sec. VI-B, pre-loaded; "
                         "suite: every 3D scenario of a folder on the known map, writes suite.md and suite.json")
    sp.add_argument("scenario", nargs="?", default="scenarios/polygon2d.yaml",
                    help="scenario YAML (default: scenarios/polygon2d.yaml); suite: a folder (default: scenarios)")
    sp.add_argument("--scenario-text", metavar="YAML", default=None, help="YAML merged on top of the scenario")
    sp.add_argument("--repeats", type=_positive_int, default=25, help="runs per algorithm and density (25)")
    sp.add_argument("--densities", type=_densities, default="0.15,0.3,0.5",
                    help="table1: required densities in Mpx/m² (0.15,0.3,0.5)")
    sp.add_argument("--out", required=True, metavar="DIR", help="experiment folder (resumes if it exists)")
    sp.add_argument("--seed", type=seed_arg, default=0, help="seed of the first repeat; repeat r uses seed + r")
    sp.add_argument("--jobs", type=_positive_int, default=1,
                    help="parallel worker processes (1); with --executor ray and no --address, the local Ray's CPUs")
    sp.add_argument("--executor", choices=("local", "ray"), default="local",
                    help="local: this machine's processes (default); ray: Ray tasks (pip extra 'ray')")
    sp.add_argument("--address", default=None, metavar="ADDR",
                    help="--executor ray: a running Ray cluster's address (auto, ray://HOST:10001); default: a "
                         "local Ray started for the sweep")
    sp.add_argument("--budget", type=_positive_int, default=None,
                    help="cap every run at this many candidate evaluations (DGC: iterations)")
    sp.add_argument("--glob-repeats", type=int, default=None,
                    help="table2/table3: Glob runs (default: --repeats; 0: none)")
    sp.add_argument("--unknown-repeats", type=int, default=0,
                    help="table2/table3: closed-loop runs from an unknown environment (paper: 5; default 0)")
    sp.add_argument("--seeds", type=_positive_int, default=10, help="suite: seeds per scene, 0..N-1 (10)")
    sp.add_argument("--bound-candidates", type=_positive_int, default=1000,
                    help="table2/table3/suite: candidate poses per robot type of the fleet's bound (1000)")
    sp.add_argument("--quiet", action="store_true", help="no progress bars")
    sp.set_defaults(fn=cmd_experiment)
    return p


def main(argv=None) -> int:
    args = make_parser().parse_args(argv)
    try:
        return args.fn(args)
    except ConfigError as e:  # `twin check` lists every problem found, the others say the first (one line)
        for problem in e.problems if args.fn is cmd_check else [e]:
            print(f"twin: error: {problem}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("twin: interrupted; finished runs are kept", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
