"""Beyond the paper: the re-seat, a basin hop for the robots of one kind after the polish and the fill.

On the building's known map the 25 runs differ mostly in where the four ground robots stand: the aerial four hold
the same places in all of them, and the worst runs put a level and a tilted Kinect in each other's places, a
local optimum that neither Alg. 1 (one robot at a time) nor the polish (small joint steps) leaves. The re-seat
takes the robots of one kind out, holds the rest, and seats that kind afresh: candidate poses aimed at the
region (`bounds.candidate_poses`) from up to 60 deg off each sample's normal, each improved alone by a small
CMA-ES against the held robots; the exact eq. (8) programme (`bounds.assignment_programme`) picks the best of
them within the fleet's counts and kept apart; the whole layout is polished from there (`polish.polish_layout`,
penalised for constraint (6)'s shortfall) and taken only if it meets (6) and beats the result (BUILD_NOTES.md,
"Session 8" and "Session 9").
"""
from __future__ import annotations

import math
import time

import cma
import numpy as np
import scipy.sparse as sp

from .bounds import assignment_programme, candidate_poses, sample_scores
from .cost import NPDEEvaluator, Sensor
from .polish import canonical_order, continued, polish_layout, violations, went_on
from .recombine import kept_apart
from .result import PlacedSensor, PlacementResult
from .species import JointParams

# How far off a sample's normal a seat's candidate may look (`RobotCamera.aim`'s spread). CC's species start on
# the normal; the building's best layouts hold a tilted ground Kinect 61 deg off it, a seat no candidate on the
# normals came near (BUILD_NOTES.md, "Session 9").
RESEAT_SPREAD = math.radians(60.0)


def improved_alone(evaluator: NPDEEvaluator, sensor_type, q, held_densities, fits, *, evaluations: int = 60,
                   sigma0: float = 0.01, seed: int = 1) -> tuple[np.ndarray, int]:
    """One candidate pose `q` of `sensor_type` improved alone: a small CMA-ES (pycma, population 6, about
    `evaluations` densities) on eq. (9) of the held network (`held_densities`) plus this sensor; a pose that does
    not `fits(q)` (collides, or stands too close to a held robot) scores 2, worse than any. Returns (the best pose
    seen, or q's own round trip through the unit box if nothing beat it; densities spent)."""
    joint = JointParams([sensor_type])
    periodic = joint.periodic

    def score(u):
        p = joint.decode(np.where(periodic, np.mod(u, 1.0), u))[0]
        if not fits(p):
            return 2.0, p, 0
        d = evaluator.density(Sensor(sensor_type.camera, sensor_type.X_WC(p)))
        return evaluator.npde_of_densities(list(held_densities) + [d]), p, 1

    x0 = joint.encode([q])
    x0 = np.where(periodic, np.mod(x0, 1.0), np.clip(x0, 0.0, 1.0))
    best_f, best_q, spent = score(x0)
    es = cma.CMAEvolutionStrategy(x0, sigma0, {
        "bounds": [[None if p else 0.0 for p in periodic], [None if p else 1.0 for p in periodic]],
        "popsize": 6, "maxfevals": evaluations, "seed": int(seed), "verbose": -9})
    while not es.stop():
        us = es.ask()
        fs = []
        for u in us:
            f, p, n = score(u)
            spent += n
            fs.append(f)
            if f < best_f:
                best_f, best_q = f, p
        es.tell(us, fs)
    return np.asarray(best_q, float), spent


def reseated_start(evaluator: NPDEEvaluator, layout: list[PlacedSensor], fleet, kind: str, *, apart=None,
                   rng: np.random.Generator, per_type: int = 300, local_evaluations: int = 60,
                   rounds: int = 3, round_evaluations: int = 200, spread: float = RESEAT_SPREAD,
                   max_evaluations: int | None = None) -> tuple[list[PlacedSensor], int]:
    """`layout` with its robots of `kind` seated afresh: the others held, `per_type` candidates per type of that
    kind in `fleet` (aimed as CC's species start but up to `spread` rad off the sample's normal, or free), each
    `improved_alone`, then the best of them as the assignment programme (eq. 8 exactly, the held robots'
    scores as the baseline) chooses within each type's `max_count` and `apart`'s groups; `recombine.kept_apart`
    for the close pairs the groups miss (a seat it pushes into a held robot goes). Then `rounds` turns in which
    each seated robot is improved alone against all the others (`round_evaluations` densities, a larger first
    step): a seat was chosen for what it adds beside the held robots, and where two seats' footprints meet one
    must turn (on the building the start's eq. (9) fell by 0.014-0.022 in these turns with candidates on the
    normals, BUILD_NOTES.md "Session 8"). The held robots stay as they are, first and in
    `polish.canonical_order`. Returns (the start, densities spent); `layout` as it is (the same list) if the kind
    has no type or no candidate fits (or `max_evaluations`, which caps the densities, leaves room for none: the
    candidates get what the held robots, the turns and the programme's choice may take)."""
    held = canonical_order([s for s in layout if s.sensor_type.kind != kind], fleet)  # the polish's order
    types = [t for t in fleet if t.kind == kind]
    seated = sum(t.max_count for t in types)
    if max_evaluations is not None and types:  # improved_alone spends at most its budget + 6 + 1 (the start)
        reserve = len(held) + 2 * seated + rounds * seated * (round_evaluations + 8)
        per_type = min(per_type, (max_evaluations - reserve) // (len(types) * (local_evaluations + 8)))
    if not types or per_type < 1:
        return layout, 0
    held_d = [evaluator.density(s.as_sensor()) for s in held]
    spent = len(held_d)

    def fits_for(t, robots=held):  # free, and apart from `robots`
        return lambda q: t.feasible(q) and (apart is None or all(apart(t, q, o.sensor_type, o.params)
                                                                    for o in robots))
    seats = []
    for t, q in candidate_poses(types, evaluator.region, rng, per_type, spread=spread):
        fits = fits_for(t)
        q, n = improved_alone(evaluator, t, q, held_d, fits, evaluations=local_evaluations,
                              seed=int(rng.integers(1, 2**31 - 1)))
        spent += n
        if fits(q):  # a start too close to a held robot that found no place that fits is no seat
            seats.append((t, q))
    if not seats:
        return layout, spent
    required = evaluator.region.required
    base = sample_scores(required, evaluator.combined(held_d)) if held_d else np.zeros(evaluator.region.size)
    gains = sp.vstack([sp.csr_matrix(np.maximum(0.0, sample_scores(
        required, evaluator.density(Sensor(t.camera, t.X_WC(q)))) - base)) for t, q in seats]).tocsr()
    spent += len(seats)
    groups = apart.conflict_groups(seats) if hasattr(apart, "conflict_groups") else []
    out = assignment_programme(gains, [types.index(t) for t, _ in seats], [t.max_count for t in types],
                               evaluator.region.weights, groups=groups)
    chosen = [PlacedSensor(*seats[k]) for k in np.flatnonzero(out["x"] > 0.5)]
    if apart is not None and chosen:  # the close pairs the groups miss; the held robots stay as they are
        spent += len(chosen)  # kept_apart scores them
        chosen = [s for s in kept_apart(evaluator, chosen, apart) if fits_for(s.sensor_type)(s.params)]
    # each seat was improved against the held robots only; now against the other seats too, in turns
    chosen_d = [evaluator.density(s.as_sensor()) for s in chosen] if rounds else []
    spent += len(chosen_d)
    for _ in range(rounds):
        for i, s in enumerate(chosen):
            t = s.sensor_type
            fits = fits_for(t, held + chosen[:i] + chosen[i + 1:])
            q, n = improved_alone(evaluator, t, s.params, held_d + chosen_d[:i] + chosen_d[i + 1:], fits,
                                  evaluations=round_evaluations, sigma0=0.02, seed=int(rng.integers(1, 2**31 - 1)))
            spent += n
            if fits(q):  # it does: every turn starts from a seat that fits; this keeps it so
                chosen[i], chosen_d[i] = PlacedSensor(t, q), evaluator.density(Sensor(t.camera, t.X_WC(q)))
                spent += 1
    return held + chosen, spent


def reseated_result(evaluator: NPDEEvaluator, result: PlacementResult, fleet, kinds, *, reseat_candidates: int = 300,
                    local_evaluations: int = 60, reseat_spread: float = RESEAT_SPREAD, **kwargs) -> PlacementResult:
    """Beyond the paper: `result` with the robots of each of `kinds` in turn seated afresh (`reseated_start`) and
    the whole layout polished from there (`polish_layout` with `kwargs`, penalised for constraint (6)'s
    shortfall); a re-seat is taken if it meets (6), is better, and its robots are free and apart. One event
    (iterations, "reseat", sensors, NPDE) per kind re-seated (none for a kind the fleet lacks, or when the
    budget leaves no room); evaluations, history and wall time go on, and `max_evaluations` caps the step's
    densities: the start gets at most half of what is left, the polish the rest."""
    cap, used = kwargs.get("max_evaluations"), 0
    apart = kwargs.get("apart")
    for j, kind in enumerate(kinds):
        left = None if cap is None else cap - used
        if not result.sensors or (left is not None and left <= 0):
            break
        t0 = time.perf_counter()
        start, spent = reseated_start(evaluator, result.sensors, fleet, kind, apart=apart,
                                      rng=np.random.default_rng([kwargs.get("seed", 0), 31, j]),
                                      per_type=reseat_candidates, local_evaluations=local_evaluations,
                                      spread=reseat_spread,
                                      max_evaluations=None if left is None else left // 2)
        if start is result.sensors and not spent:
            continue
        npde, sensors, evaluations = result.npde, result.sensors, result.evaluations + spent
        history = list(result.history)
        rest = None if left is None else left - spent
        if start is not result.sensors and start and (rest is None or rest > 0):
            q = polish_layout(evaluator, start, **{**kwargs, "max_evaluations": rest, "penalise_shortfall": True})
            history += went_on(evaluations, npde, q)
            evaluations += q.evaluations
            if q.npde < npde and not violations([s.sensor_type for s in q.layout], [s.params for s in q.layout],
                                                apart):  # the polish keeps a start that fits; so does this
                npde, sensors = q.npde, q.layout
        used += evaluations - result.evaluations
        result = continued(result, t0, "reseat", npde=npde, sensors=sensors, evaluations=evaluations,
                           history=history)
    return result
