"""`make bench`: speed figures (not tests). Prints evaluations per second with and without the cache of
representatives' densities, their ratio, the evaluator's paths beside the ray-casting limit, one known-map
museum run, one closed-loop museum and building run each (with where the time went), the guard's map check
at one capture beside the map-wide trees it replaced, the building's bound,
and the wall time of one Table I CC run per density.

Usage: python bench/run.py [--quick]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from twin.pipeline import build_problem, run_algorithm  # noqa: E402
from twin.placement.cost import CachedNetwork, Sensor  # noqa: E402
from twin.scenario import load_scenario  # noqa: E402

SCENARIO = ROOT / "scenarios" / "polygon2d.yaml"


def rate(fn, seconds: float = 2.0) -> float:
    fn()
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        fn()
        n += 1
    return n / (time.perf_counter() - t0)


def bench_cache(n_sensors: int = 6) -> None:
    problem = build_problem(load_scenario(SCENARIO), seed=0)
    ev, st = problem.evaluator, problem.sensor_type
    rng = np.random.default_rng(0)
    layout = [Sensor(st.camera, st.X_WC(st.sample_initial(rng) + [0, 0, 1.0, 0])) for _ in range(n_sensors)]
    cache = CachedNetwork(ev)
    for k, s in enumerate(layout):
        cache.set(k, ev.density(s))
    cand = [Sensor(st.camera, st.X_WC(st.sample_initial(rng) + [0, 0, 1.0, 0])) for _ in range(64)]
    it = iter(range(10**12))

    def cached():
        c = cand[next(it) % 64]
        cache.score(2, ev.density(c))

    def uncached():
        c = cand[next(it) % 64]
        ev.npde(layout[:2] + [c] + layout[3:])

    r_c, r_u = rate(cached), rate(uncached)
    print(f"candidate evaluations/s, m = {ev.region.size}, n = {n_sensors} sensors: "
          f"cached {r_c:,.0f}, uncached {r_u:,.0f}, ratio {r_c / r_u:.2f}x")


def bench_table1_runs(densities=(0.15, 0.3, 0.5), seed: int = 0) -> None:
    for d in densities:
        s = load_scenario(SCENARIO, override_text=yaml.safe_dump({"region": {"density": d * 1e6}}))
        problem = build_problem(s, seed=seed)
        t0 = time.perf_counter()
        r = run_algorithm(problem, algorithm="cc", seed=seed)
        print(f"one Table I CC run, d = {d} Mpx/m², seed {seed}: {time.perf_counter() - t0:.1f} s wall, "
              f"{r.evaluations} evaluations, {len(r.sensors)} sensors, NPDE {r.npde:.4f}")


def bench_evaluator(names=("museum", "warehouse", "assembled", "warehouse aimed"), lam: int = 8,
                    rounds: int = 3) -> None:
    """Issue 18: candidate evaluations/s (density + visibility, m = 2000), today's path beside the one before
    it, in one run, interleaved (best of `rounds` 1-s windows each, as the machine's speed drifts):
    `all rays` (a ray to every sample, as before issue 18), `culled` (rays only where d > 0, one pose a call),
    `batched` (λ poses a call, as CC's species ask), and the Embree limit: the batched path's own rays alone.
    Poses are drawn as CC's new species are (`sample_initial`); `aimed` turns each toward a sample of the
    region, as CC's candidates soon are, so more samples are in view (more rays, more of eq. 1).
    `assembled` is the warehouse's region among 1.4M triangles (bench/scenes.py)."""
    from scenes import assembled
    from twin.pipeline3d import build_problem3d
    from twin.placement.camera import as_matrix, pixel_density_T
    from twin.placement.cost import NPDEEvaluator
    from twin.placement.visibility import EmbreeVisibility
    for name in names:
        scene = "warehouse" if name == "assembled" else name.split()[0]
        problem = build_problem3d(load_scenario(ROOT / "scenarios" / f"{scene}.yaml"), seed=0)
        ev, region, V, F = problem.evaluator, problem.evaluator.region, problem.V, problem.F
        if name == "assembled":
            V, F = assembled(V, F, 1_000_000)
            ev = NPDEEvaluator(region, combination=ev.combination,
                               visibility=EmbreeVisibility(V, F, region.points_W, region.normals_W))
        vis, p_WQ, n_W = ev.visibility, region.points_W.T.copy(), region.normals_W.T.copy()
        rng = np.random.default_rng(1)
        poses = []
        for t in problem.types * (64 // len(problem.types)):
            q = t.sample_initial(rng)
            if name.endswith("aimed"):  # yaw toward a random sample of the region
                p_WA = region.points_W[rng.integers(region.size)]
                q[-1] = np.arctan2(p_WA[1] - q[1], p_WA[0] - q[0]) % (2 * np.pi)
            poses.append(Sensor(t.camera, t.X_WC(q)))
        batches = [poses[a:a + lam] for a in range(0, len(poses), lam)]
        rays = []
        for batch in batches:
            X = [as_matrix(s.X_WC) for s in batch]
            rays.append((np.array([M[:3, 3] for M in X]),
                         [np.flatnonzero(pixel_density_T(s.camera, M, p_WQ, n_W)) for s, M in zip(batch, X)]))
        it = iter(range(10**12))

        def all_rays():  # eq. (2) as before issue 18
            s = poses[next(it) % len(poses)]
            np.where(vis(s.camera, s.X_WC), pixel_density_T(s.camera, as_matrix(s.X_WC), p_WQ, n_W), 0.0)

        paths = {"all rays": (all_rays, 1), "culled": (lambda: ev.density(poses[next(it) % len(poses)]), 1),
                 "batched": (lambda: ev.densities(batches[next(it) % len(batches)]), lam),
                 "rays alone": (lambda: vis.seen_many(*rays[next(it) % len(rays)]), lam)}
        best = dict.fromkeys(paths, 0.0)
        for _ in range(rounds):
            for key, (fn, per_call) in paths.items():
                best[key] = max(best[key], per_call * rate(fn, 1.0))
        n_rays = np.mean([sum(len(w) for w in r[1]) / lam for r in rays])
        print(f"{name} ({len(F):,} triangles, m = {region.size}, {n_rays:.0f} rays per pose, λ = {lam}): "
              f"evaluations/s " + ", ".join(f"{k} {v:,.0f}" for k, v in best.items())
              + f"; batched / all rays {best['batched'] / best['all rays']:.1f}x, "
              f"batched / rays alone {best['batched'] / best['rays alone']:.2f}")


def bench_3d_backends(names=("museum", "warehouse")) -> None:
    """Candidate evaluations per second (one sensor: density + visibility, m = 2000) for each backend."""
    from twin.pipeline3d import build_problem3d
    for name in names:
        path = ROOT / "scenarios" / f"{name}.yaml"
        rates = {}
        for backend in ("embree", "render"):
            problem = build_problem3d(load_scenario(path), seed=0, backend=backend)
            rng = np.random.default_rng(1)
            types = problem.types
            poses = []
            while len(poses) < 32:
                t = types[len(poses) % len(types)]
                poses.append(Sensor(t.camera, t.X_WC(t.sample_initial(rng))))
            it = iter(range(10**12))
            rates[backend] = rate(lambda: problem.evaluator.density(poses[next(it) % 32]), 3.0)
        print(f"{name} ({len(problem.F)} triangles, m = {problem.region.size}): candidate evaluations/s "
              f"embree {rates['embree']:,.0f}, render (RenderDepthImage) {rates['render']:,.0f}, "
              f"ratio {rates['embree'] / rates['render']:.1f}x")


def bench_museum_run(seed: int = 0) -> None:
    from twin.pipeline3d import build_problem3d, run_placement3d
    t0 = time.perf_counter()
    problem = build_problem3d(load_scenario(ROOT / "scenarios" / "museum.yaml"), seed=seed)
    t1 = time.perf_counter()
    r = run_placement3d(problem, algorithm="cc", seed=seed)
    print(f"one museum run (known map), seed {seed}: build {t1 - t0:.1f} s + CC {time.perf_counter() - t1:.1f} s, "
          f"NPDE {r.npde:.4f}, {len(r.sensors)} robots, {r.evaluations} evaluations")


def bench_mission(name: str = "museum", goal_s: float = 600.0, seed: int = 0) -> None:
    """One closed-loop run (unknown map) with where the time went: the museum (issue 4's goal, <= 10 min on this
    machine) and the building (issue 16's, <= 5 min)."""
    from twin.mission import Mission
    from twin.pipeline3d import build_problem3d
    t0 = time.perf_counter()
    problem = build_problem3d(load_scenario(ROOT / "scenarios" / f"{name}.yaml"), seed=seed)
    t1 = time.perf_counter()
    rec = Mission(problem, seed=seed).run()
    wall = time.perf_counter() - t1
    split = rec["timings_s"]
    other = wall - sum(split.values())
    print(f"one {name} mission (unknown map), seed {seed}: build {t1 - t0:.1f} s + mission {wall:.1f} s wall "
          f"(goal <= {goal_s:.0f} s), {rec['sim_time_s']:.0f} s simulated, NPDE {rec['npde']:.4f} in sample, "
          f"{rec['npde_out_of_sample']:.4f} out of sample (true geometry), {len(rec['rounds'])} rounds, "
          f"collisions {sum(rec['collisions'].values())}")
    print("  split: " + ", ".join(f"{k} {v:.1f} s ({100 * v / wall:.0f} %)" for k, v in split.items())
          + f", other {other:.1f} s")


def bench_bound(seed: int = 0, per_type: int = 300) -> None:
    """The fleet's no-overlap programme on the building (placement/bounds.py, as `fleet_bound` and the suite
    run it): its candidates' densities and HiGHS, which stops at 30 s with its best solution."""
    import numpy as np
    from twin.pipeline3d import KeepApart, build_problem3d
    from twin.placement.bounds import CandidateProgramme
    scenario = load_scenario(ROOT / "scenarios" / "building.yaml")
    problem = build_problem3d(scenario, seed=seed)
    t0 = time.perf_counter()
    programme = CandidateProgramme(problem.evaluator, problem.types, np.random.default_rng(seed), per_type,
                                   apart=KeepApart(scenario))
    t1 = time.perf_counter()
    out = programme.solve(time_limit=30.0)
    t2 = time.perf_counter()
    print(f"one no-overlap programme, building, {len(programme.poses)} candidates, {len(programme.groups)} "
          f"keep-apart groups: candidates {t1 - t0:.1f} s + HiGHS {t2 - t1:.1f} s "
          f"({'optimal' if out['optimal'] else 'stopped'}), bound over these candidates {out['bound']:.4f}")


def bench_guard(robots: int = 8, pillars: int = 20, resolution: float = 0.1) -> None:
    """The guard's map check at one capture (`guard.blocked_ahead` for each moving robot) beside the map-wide
    KD-trees it replaced (one per robot kind, built from every voxel at each capture, then queried). The map:
    a 20 m x 20 m room 3 m tall, its floor, walls and ceiling as voxels (about 100k), and a few pillars that
    block some of the robots' random paths."""
    from types import SimpleNamespace

    from scipy.spatial import cKDTree

    from twin.mission.guard import blocked_ahead, obstacle_points
    from twin.motion.trajectory import trapezoid_trajectory
    from twin.plant.bodies import ROBOT_RADIUS
    rng = np.random.default_rng(0)
    c = np.arange(-10.0, 10.0, resolution) + 0.5 * resolution
    z = np.arange(0.0, 3.0, resolution) + 0.5 * resolution
    X, Y = np.meshgrid(c, c, indexing="ij")
    slabs = [np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, h)]) for h in (z[0], z[-1])]
    A, Z = np.meshgrid(c, z, indexing="ij")
    walls = [np.column_stack(cols) for w in (c[0], c[-1]) for cols in
             ((np.full(A.size, w), A.ravel(), Z.ravel()), (A.ravel(), np.full(A.size, w), Z.ravel()))]
    posts = [np.column_stack([np.full(z.size, x), np.full(z.size, y), z])
             for x, y in np.round(rng.uniform(-7, 7, (pillars, 2)) / resolution) * resolution + 0.5 * resolution]
    occupied = np.vstack(slabs + walls + posts)
    paths = [trapezoid_trajectory([rng.uniform(-8, 8, 2), rng.uniform(-8, 8, 2)], v_max=0.4, a_max=0.5,
                                  yaw_start=0.0, yaw_goal=0.0, yaw_rate_max=1.0) for _ in range(robots)]
    r = SimpleNamespace(kind="ground", spec=SimpleNamespace(clearance=0.1))

    def local():
        points = obstacle_points(occupied, resolution)["ground"]
        return [blocked_ahead(r, p, 0.0, points, resolution) for p in paths]

    def map_wide():
        points = obstacle_points(occupied, resolution)
        trees = {k: cKDTree(v) for k, v in points.items()}
        need = ROBOT_RADIUS["ground"] + 0.5 * r.spec.clearance + 0.5 * resolution
        return [bool((trees["ground"].query(p.values(np.arange(0.0, p.end_time(), 0.1))[:, :2],
                                            distance_upper_bound=need)[0] < need).any()) for p in paths]

    answers = local()
    assert answers == map_wide() and 0 < sum(answers) < robots  # the same answers, and not all alike
    r_l, r_m = rate(local), rate(map_wide)
    print(f"guard at one capture, a room of {len(occupied):,} voxels, {robots} ground robots ({sum(answers)} "
          f"blocked): per-path trees {1e3 / r_l:.1f} ms, map-wide trees {1e3 / r_m:.1f} ms, ratio {r_l / r_m:.1f}x")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="only the evaluator figures")
    args = ap.parse_args()
    bench_cache()
    bench_evaluator()
    bench_3d_backends()
    bench_guard()
    if not args.quick:
        bench_museum_run()
        bench_mission("museum", 600.0)
        bench_mission("building", 300.0)
        bench_bound()
        bench_table1_runs()


if __name__ == "__main__":
    main()
