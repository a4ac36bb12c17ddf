"""What each `twin` command does (`cmd_*`, which cli.py calls): load the scenario, run the pipeline, print
its summary; kept apart from the parser so that cli.py only parses and calls."""
from __future__ import annotations

import sys
from pathlib import Path

from .typed_yaml import ConfigError


def summary_npde(rec: dict) -> str:
    """The CLI's NPDE figure: `NPDE 0.0012 (out of sample 0.0031, 10000 fresh samples)`."""
    text = f"NPDE {rec['npde']:.4f}"
    if rec.get("npde_out_of_sample") is not None:
        text += f" (out of sample {rec['npde_out_of_sample']:.4f}, {rec['samples_out_of_sample']} fresh samples)"
    return text


def _scenario(args):
    from .scenario import load_scenario
    return load_scenario(args.scenario, override_text=args.scenario_text)


def _start_meshcat(live: bool, port: int):
    """Meshcat on localhost: on `port` when the run is shown live; otherwise on any free port, only for the
    pages it writes (scene.html, replay.html), without Drake's "Meshcat listening" line."""
    import logging

    from .plant.view import connection_help, start_meshcat
    if live:
        meshcat = start_meshcat(port)
        print(connection_help(meshcat), flush=True)
        return meshcat
    drake = logging.getLogger("drake")  # pydrake ties its C++ log level to this logger's
    level = drake.level
    drake.setLevel(logging.WARNING)
    try:
        return start_meshcat(0)
    finally:
        drake.setLevel(level)


def _warn(rec: dict, scenario) -> None:
    """A run that misses its target or holds a robot contributing less than T_c says so, one line each."""
    from .pipeline import shortfall_warnings
    for line in shortfall_warnings(rec, scenario.optimiser):
        print(line, file=sys.stderr, flush=True)


def _write_2d(problem, result, out: Path, scenario, title: str) -> dict:
    """A 2D run's result.json and layout.png (its title ends with the out-of-sample NPDE); warns as `_warn`."""
    from .figures import layout_png
    from .pipeline import result_record, write_json
    record = result_record(problem, result)
    write_json(out / "result.json", record)
    layout_png(out / "layout.png", problem, result.sensors,
               title=f"{title} (out of sample {record['npde_out_of_sample']:.4f})")
    _warn(record, scenario)
    return record

def cmd_check(args) -> int:
    """Validate completely, the file's values and the scene's geometry (starts, region) in one pass, every
    problem at once (`main` prints them); then say what a run can expect (`checks.report`)."""
    from .pipeline3d import build_problem3d
    from .scenario import Scenario3d, read_scenario
    from .scenario_checks import SCENE_KEYS, in_scene, scenario_summary, scene_sound
    from .typed_yaml import raise_problems
    scenario, problems = read_scenario(args.scenario, override_text=args.scenario_text)
    if isinstance(scenario, Scenario3d):
        if scene_sound(problems):
            try:
                problem = build_problem3d(scenario, seed=scenario.seed, file=args.scenario)
            except ConfigError as e:
                problems += e.problems
        elif not all(map(in_scene, problems)):  # the other keys were checked: say why the scene waits
            print(f"twin: the scene (starts, region) is checked once {', '.join(SCENE_KEYS)} have no problem",
                  file=sys.stderr)
    raise_problems(problems)
    if not isinstance(scenario, Scenario3d):
        print(f"ok: {scenario_summary(scenario)}")
        return 0
    from .checks import report
    for line in report(problem, bound_candidates=args.bound_candidates if args.bound else 0,
                       free_space=args.free_space):
        print(line)
    return 0


def cmd_init(args) -> int:
    """Write a scenario from meshes and a view, then check it (`init.write_scenario`)."""
    from .init import write_scenario
    for line in write_scenario(args.meshes, args.view_from, args.view_at, out=Path(args.out), hfov=args.hfov,
                               resolution=args.resolution, fleet=args.fleet, force=args.force):
        print(line)
    return 0


def cmd_mission(args, scenario) -> int:
    """--map unknown | PATH.bt: the closed loop (twin/mission/); Ctrl-C writes what there is, marked incomplete."""
    from .mission import Mission, MissionError, parse_failures, write_mission_outputs
    from .perception.octomap_map import OccupancyMap
    from .pipeline3d import build_problem3d
    seed = scenario.seed if args.seed is None else args.seed
    try:
        failures = parse_failures(args.fail)
    except ValueError as e:
        raise ConfigError(args.scenario, "--fail", str(e)) from None
    initial = None
    if args.map != "unknown":
        path = Path(args.map)
        if not path.is_file() or path.suffix != ".bt":
            raise ConfigError(args.map, "--map", "must be 'known', 'unknown' or an existing OctoMap .bt file")
        initial = OccupancyMap.read(path)
    meshcat = _start_meshcat(args.meshcat, args.meshcat_port)
    problem = build_problem3d(scenario, seed=seed, file=args.scenario, meshcat=meshcat)
    log = (lambda *_: None) if args.quiet else (lambda text: print(text, flush=True))
    try:
        mission = Mission(problem, seed=seed, initial_map=initial, map_label=args.map, failures=failures,
                          meshcat=meshcat, log=log, live=args.meshcat)
    except (MissionError, ValueError) as e:
        raise ConfigError(args.scenario, "fleet", str(e)) from None
    out = Path(args.out)
    try:
        mission.run()
    except KeyboardInterrupt:
        print("twin: interrupted; writing the run so far (marked incomplete)", file=sys.stderr, flush=True)
        rec = write_mission_outputs(mission, out)
        print(f"incomplete: NPDE {rec['npde']:.4f} (true geometry) -> {out}/result.json", file=sys.stderr)
        return 130
    except Exception as e:  # a bug or a Drake error: keep what the mission did, then report it
        mission.stop_reason = f"error: {type(e).__name__}: {e}"
        write_mission_outputs(mission, out)
        print(f"twin: the mission stopped on an error; the run so far is in {out}/result.json", file=sys.stderr)
        raise
    rec = write_mission_outputs(mission, out)
    _warn(rec, scenario)
    if not args.quiet:
        c = rec["collisions"]
        print(f"mission: {summary_npde(rec)} on the true geometry ({rec['npde_map']:.4f} on the map) with "
              f"{len(rec['sensors'])} robots, {rec['sim_time_s']:.0f} s simulated, {rec['wall_time_s']:.0f} s wall, "
              f"collisions {c['robot_environment']} + {c['robot_robot']} -> {out}/result.json")
    return 0


def cmd_run3d(args, scenario) -> int:
    if args.map != "known":
        return cmd_mission(args, scenario)
    from .outputs3d import live_updates, write_outputs3d
    from .pipeline3d import build_problem3d, run_placement3d
    from .plant.view import TwinView
    seed = scenario.seed if args.seed is None else args.seed
    meshcat = _start_meshcat(args.meshcat, args.meshcat_port)
    problem = build_problem3d(scenario, seed=seed, backend=args.visibility, file=args.scenario, meshcat=meshcat)
    view = TwinView(problem, meshcat)
    result = run_placement3d(problem, algorithm=args.algorithm or scenario.optimiser.algorithm, seed=seed,
                             on_iteration=live_updates(problem, view) if args.meshcat else None)
    out = Path(args.out)
    rec = write_outputs3d(problem, result, out, view=view)
    _warn(rec, scenario)
    if not args.quiet:
        robots = ", ".join(s["robot"] for s in rec["sensors"])
        print(f"{result.algorithm}: {summary_npde(rec)} with {len(rec['sensors'])} robots ({robots}), "
              f"{result.evaluations} evaluations, {result.wall_time_s:.1f} s -> {out}/result.json")
    return 0


def cmd_run(args) -> int:
    from .pipeline import build_problem, run_algorithm
    from .scenario import Scenario3d
    scenario = _scenario(args)
    if isinstance(scenario, Scenario3d):
        return cmd_run3d(args, scenario)
    seed = scenario.seed if args.seed is None else args.seed
    problem = build_problem(scenario, seed=seed)
    result = run_algorithm(problem, algorithm=args.algorithm or scenario.optimiser.algorithm, seed=seed)
    out = Path(args.out)
    record = _write_2d(problem, result, out, scenario,
                       f"{scenario.name} {result.algorithm}: {len(result.sensors)} sensors, NPDE {result.npde:.4f}")
    if not args.quiet:
        print(f"{result.algorithm}: {summary_npde(record)} with {len(result.sensors)} sensors "
              f"(lower bound {record['lower_bound_sensors']}), {result.evaluations} evaluations, "
              f"{result.wall_time_s:.1f} s -> {out}/result.json")
    return 0


def cmd_evaluate(args) -> int:
    from .pipeline import build_problem, evaluate_layout, load_layout
    from .scenario import Scenario3d
    scenario = _scenario(args)
    if isinstance(scenario, Scenario3d):
        from .outputs3d import evaluate_layout3d, load_layout3d
        from .pipeline3d import build_problem3d
        from .plant.view import TwinView
        meshcat = _start_meshcat(False, 0)
        seed = scenario.seed if args.seed is None else args.seed
        problem = build_problem3d(scenario, seed=seed, file=args.scenario, meshcat=meshcat)
        sensors = load_layout3d(problem, args.layout)
        rec = evaluate_layout3d(problem, sensors, Path(args.out), view=TwinView(problem, meshcat))
        _warn(rec, scenario)
        print(f"{summary_npde(rec)} with {len(sensors)} robots -> {args.out}/result.json")
        return 0
    seed = scenario.seed if args.seed is None else args.seed
    problem = build_problem(scenario, seed=seed)
    result = evaluate_layout(problem, load_layout(problem, args.layout))
    result.seed = seed
    out = Path(args.out)
    record = _write_2d(problem, result, out, scenario, f"{scenario.name}: given layout, NPDE {result.npde:.4f}")
    print(f"{summary_npde(record)} with {len(result.sensors)} sensors -> {out}/result.json")
    return 0


def _executor(args):
    """--executor local (a process pool of --jobs) or ray (a local Ray of --jobs CPUs, or --address's cluster)."""
    from .executor import LocalExecutor, RayExecutor
    if args.executor == "local":
        return LocalExecutor(args.jobs)
    import importlib.util
    if importlib.util.find_spec("ray") is None:
        raise ConfigError("--executor", "ray", "Ray is not installed: `pip install 'twin[ray]'` (make setup installs "
                                              "it), or use --executor local") from None
    return RayExecutor(address=args.address, jobs=args.jobs)


def cmd_experiment(args) -> int:
    from .experiments2d import experiment_fig3, experiment_table1
    if args.which == "suite":
        return cmd_suite(args)
    if args.which in ("table2", "table3") and args.scenario == "scenarios/polygon2d.yaml":
        args.scenario = "scenarios/building.yaml" if args.which == "table2" else "scenarios/museum.yaml"
    _scenario(args)  # validate before starting any job
    overrides = args.scenario_text or ""
    if args.budget is not None:
        import yaml
        from .typed_yaml import merge
        overrides = yaml.safe_dump(merge(yaml.safe_load(overrides) or {},
                                         {"optimiser": {"max_evaluations": args.budget}}))
    executor = _executor(args)
    out = Path(args.out)
    if args.which in ("table2", "table3"):
        from .experiments3d import experiment_table3d
        experiment_table3d(args.scenario, repeats=args.repeats, out=out, seed=args.seed, executor=executor,
                           quiet=args.quiet, overrides=overrides, glob_repeats=args.glob_repeats,
                           unknown_repeats=args.unknown_repeats, bound_candidates=args.bound_candidates)
        print(next(out.glob("*_table.md")).read_text())
        return 0
    if args.which == "fig3":
        s = experiment_fig3(args.scenario, repeats=args.repeats, out=out, seed=args.seed, executor=executor,
                            quiet=args.quiet, overrides=overrides)
        for row in s["rows"]:
            print(f"{row['algorithm']}: NPDE out of sample {row['npde_out_of_sample_mean']:.4f} ± "
                  f"{row['npde_out_of_sample_std']:.4f} (in sample {row['npde_mean']:.4f} ± {row['npde_std']:.4f}), "
                  f"H {row['area_per_pixel_mean']:.3g}")
    else:
        densities = [float(d) * 1e6 for d in args.densities.split(",")]
        experiment_table1(args.scenario, repeats=args.repeats, densities=densities, out=out, seed=args.seed,
                          executor=executor, quiet=args.quiet, overrides=overrides)
        print((out / "table1.md").read_text())
    return 0


def cmd_suite(args) -> int:
    """`twin experiment suite DIR --seeds N`: every 3D scenario of DIR, known map (twin/suite.py)."""
    from .suite import experiment_suite, suite_scenarios
    folder = Path("scenarios" if args.scenario == "scenarios/polygon2d.yaml" else args.scenario)
    if not folder.is_dir():
        raise ConfigError(folder, "", "is not a folder: `twin experiment suite` runs every scenario of a folder")
    scenes, _ = suite_scenarios(folder)  # every file is validated before any job starts
    if not scenes:
        raise ConfigError(folder, "", "holds no 3D scenario (a *.yaml with an `environment` key)")
    if args.budget is not None:
        import yaml
        from .typed_yaml import merge
        args.scenario_text = yaml.safe_dump(merge(yaml.safe_load(args.scenario_text or "") or {},
                                                  {"optimiser": {"max_evaluations": args.budget}}))
    out = Path(args.out)
    experiment_suite(folder, seeds=args.seeds, out=out, executor=_executor(args), quiet=args.quiet,
                     overrides=args.scenario_text or "", bound_candidates=args.bound_candidates)
    print((out / "suite.md").read_text())
    return 0
