"""One study task: simulate a configuration's log with Cosserat, estimate it with every method,
score the runs. Plain data in and out (picklable), so tasks run anywhere."""

from __future__ import annotations

import copy
import itertools
import math

import numpy as np

import ctrforce

from .. import tracking
from ..calibration import modified_robot
from .floor import floor_force_error_pct

SHAPE_SAMPLES = 10  # shape error: mean backbone error over the last 10 samples of a run
BACKBONE = np.linspace(0.0, 1.0, 21)


def tasks(spec):
    """The study's tasks as plain data and core objects (all picklable), in a fixed order."""
    robot = ctrforce.parse_robot_toml(spec.robot_toml, "study robot")  # pickled as its robot file
    out = []
    grid = itertools.product(
        range(len(spec.configurations)),
        range(spec.draws),
        enumerate(spec.layouts),
        enumerate(spec.noise_levels),
        range(spec.noise_seeds),
        spec.profiles,
        spec.mismatch,
        enumerate(spec.placements),
    )
    for c, d, (li, layout), (ni, noise), si, profile, (parameter, level), (pi, placement) in grid:
        task = len(out)
        # The noise stream of (configuration, draw, noise level, seed): the same for every
        # layout, profile and mismatch, so that they compare on one realisation.
        noise_seed = int(np.random.SeedSequence([spec.seed, c, d, ni, si]).generate_state(1)[0])
        out.append(
            {
                "task": task,
                "first_run": task * len(spec.methods),
                "configuration": c,
                "draw": d,
                "layout_index": li,
                "noise_index": ni,
                "seed_index": si,
                "q": [float(x) for x in spec.configurations[c]],
                "layout": layout,
                "noise_rms_3d_m": noise,
                "noise_seed": noise_seed,
                "load_type": spec.load_type,
                "load": _draw_load(spec, c, d).tolist(),
                "profile": profile,
                "mismatch_parameter": parameter,
                "mismatch_level": level,
                "tell_noise": spec.tell_noise,
                "model_floor": spec.model_floor,
                "s_range": list(placement),
                "placement_index": pi,
                "robot": robot,
                "samples": spec.samples,
                "dt": spec.dt,
                "skip": spec.skip,
                "methods": spec.methods,
            }
        )
        # The scenario travels as an object (it pickles as its file), made once here.
        out[-1]["scenario"] = ctrforce.parse_scenario_toml(scenario_toml(out[-1]), f"study task {task}")
    return out


def _draw_load(spec, c, d):
    """The load vector of (configuration c, draw d): the same for every layout, noise and seed."""
    rng = np.random.default_rng([spec.seed, 1, c, d])
    m = spec.magnitude
    if m["distribution"] == "uniform":
        mag = rng.uniform(m["low"], m["high"])
    elif m["distribution"] == "loguniform":
        mag = math.exp(rng.uniform(math.log(m["low"]), math.log(m["high"])))
    elif m["distribution"] == "choice":
        mag = m["values"][rng.integers(len(m["values"]))]
    else:  # normal, redrawn until positive
        mag = -1.0
        while mag <= 0:
            mag = rng.normal(m["mean"], m["std"])
    direction = spec.direction[d % len(spec.direction)] if isinstance(spec.direction, tuple) else spec.direction
    if isinstance(direction, str):
        v = rng.normal(size=3)
        if direction in ("lateral", "oblique"):
            v[2] = 0.0
        u = v / np.linalg.norm(v)
        if direction == "oblique":  # 45 deg between the lateral plane and the base z axis
            u = (u + np.array([0.0, 0.0, 1.0])) / math.sqrt(2.0)
    else:
        u = direction
    return mag * u


def scenario_toml(task):
    """The scenario of one task: hold q for `samples` samples under the task's load."""
    q = task["q"]
    lines = [
        f'name = "study task {task["task"]}"',
        f"samples = {task['samples']}",
        f"dt = {task['dt']!r}",
        f"sensors = {task['layout']!r}",
        f"noise_rms_3d = {task['noise_rms_3d_m']!r}",
        f"noise_seed = {task['noise_seed']}",
        "[path]",
        f"waypoints = [{q!r}, {q!r}]",
        "[[load]]",
    ]
    if task["load_type"] == "distributed":
        lines.append('type = "distributed"')
    if task["load_type"] == "tip":
        lines += _profile_lines(task)
    elif task["load_type"] == "point":
        lines += ['type = "point_contact"', f"force = {task['load']!r}", f"at = {task['s_range'][0]!r}"]
    else:
        lines += [
            f"per_length = {task['load']!r}",
            f"s_begin = {task['s_range'][0]!r}",
            f"s_end = {task['s_range'][1]!r}",
        ]
    return "\n".join(lines) + "\n"


def _profile_lines(task):
    """The [[load]] keys of a tip load with the task's profile (spec.PROFILES)."""
    f, profile, T = task["load"], task.get("profile", "constant"), task["samples"] * task["dt"]
    if profile == "constant":
        return ['type = "tip"', f"force = {f!r}"]
    if profile == "contact":
        return ['type = "contact"', f"force = {f!r}", f"t_on = {0.3 * T!r}", f"t_off = {0.8 * T!r}"]
    if profile == "turning":
        return [
            'type = "turning"',
            f"force = {f!r}",
            "axis = [0.0, 0.0, 1.0]",
            f"rate = {math.pi / 4!r}",
            "ramp_amplitude = 0.25",
            "ramp_period = 2.0",
        ]
    sigma = 0.2 * float(np.linalg.norm(f))
    return ['type = "wiener"', f"force = {f!r}", f"sigma = {sigma!r}", f"seed = {task['noise_seed'] % 2**31}"]


def _truth(robot, task):
    """The simulated robot: the given one, or its precurvatures or stiffnesses (E and G) off by
    the task's mismatch on every tube."""
    parameter, level = task.get("mismatch_parameter", "none"), task.get("mismatch_level", 0.0)
    if parameter == "none" or level == 0:
        return robot
    f = 1.0 + level
    if parameter == "precurvature":
        return modified_robot(robot, precurvature=[t.precurvature * f for t in robot.tubes])
    return modified_robot(
        robot,
        youngs_modulus=[t.youngs_modulus * f for t in robot.tubes],
        shear_modulus=[t.shear_modulus * f for t in robot.tubes],
    )


def run_task(task):
    """Simulate one task's log with Cosserat and estimate it with every method. Returns
    {"runs": [row per method], "samples": [rows]}; a simulation that fails gives failed rows."""
    robot, scenario = task["robot"], task["scenario"]
    base = _base_row(task)
    try:
        sim = ctrforce.simulate(_truth(robot, task), scenario)
    except Exception as e:  # noqa: BLE001 -- no stable equilibrium etc.: a failed run, recorded
        err = f"{type(e).__name__}: {' '.join(str(e).split())}"
        return {
            "runs": [_failed(task, base, k, label, err) for k, (label, _, _) in enumerate(task["methods"])],
            "samples": [],
        }
    tip = sim[-1].true_tip
    base |= {
        "true_tip_x": float(tip[0]),
        "true_tip_y": float(tip[1]),
        "true_tip_z": float(tip[2]),
        "snaps": int(sum(s.snapped for s in sim)),
    }
    if task.get("model_floor"):
        base["floor_force_error_pct"] = floor_force_error_pct(robot, sim, task["layout"], task["skip"])
    runs, rows = [], []
    for k, (label, method, options) in enumerate(task["methods"]):
        try:
            r, srows = _estimate_run(robot, scenario, sim, task, method, options)
        except Exception as e:  # noqa: BLE001 -- an estimator that cannot start: recorded
            runs.append(_failed(task, base, k, label, f"{type(e).__name__}: {' '.join(str(e).split())}"))
            continue
        run_id = task["first_run"] + k
        runs.append(base | {"run": run_id, "method": label, "status": "ok", "error": ""} | r)
        rows += [{"run": run_id} | s for s in srows]
    return {"runs": runs, "samples": rows}


SCORES = (
    "tip_error_pct",
    "force_error_pct",
    "lateral_error_pct",
    "shape_error_pct",
    "identifiability",
    "coverage_x",
    "coverage_y",
    "coverage_z",
    "no_equilibrium",
    "location_error_mm",
    "location_coverage",
)


def _base_row(task):
    return {
        "task": task["task"],
        "configuration": task["configuration"],
        "draw": task["draw"],
        "layout": ",".join(f"{f:g}" for f in task["layout"]),
        "sensors": len(task["layout"]),
        "noise_rms_3d_m": task["noise_rms_3d_m"],
        "noise_seed": task["noise_seed"],
        "q": task["q"],
        "load_type": task["load_type"],
        "load_x": task["load"][0],
        "load_y": task["load"][1],
        "load_z": task["load"][2],
        "load_magnitude": float(np.linalg.norm(task["load"])),
        "profile": task.get("profile", "constant"),
        "load_s_begin": task["s_range"][0],
        "load_s_end": task["s_range"][1],
        "mismatch_parameter": task.get("mismatch_parameter", "none"),
        "mismatch_level": task.get("mismatch_level", 0.0),
        "true_tip_x": math.nan,
        "true_tip_y": math.nan,
        "true_tip_z": math.nan,
        "snaps": 0,
        "floor_force_error_pct": math.nan,
    }


def _failed(task, base, k, label, error):
    row = base | {"run": task["first_run"] + k, "method": label, "status": "failed", "error": error}
    return row | {s: (0 if s == "no_equilibrium" else math.nan) for s in SCORES}


def _estimate_run(robot, scenario, sim, task, method, options):
    # The method's options as the spec parsed them (spec.MethodOptions); a copy, since the
    # iekf may be told the log's noise and serial runs share the spec's objects.
    opt, pcs = copy.deepcopy(options.observer), copy.deepcopy(options.pcs)
    told = task.get("tell_noise", True) and not options.fixes_noise
    if method == "iekf" and told:  # the log's noise, as in tracking
        for key, v in tracking.iekf_noise(scenario).items():
            opt.set(key, v)
    if options.forces is not None:
        forces = list(options.forces[0])
    else:
        forces = [1.0] if task["load_type"] == "tip" else list(task["layout"])
    line = options.forces[2] if options.forces is not None else 0
    if line < 0:
        est = ctrforce.Estimator.patch_load(robot, list(task["layout"]), opt, pcs)
    elif line:
        est = ctrforce.Estimator.line_load(robot, line, list(task["layout"]), opt, pcs)
    else:
        est = ctrforce.Estimator(robot, forces, list(task["layout"]), opt, pcs)
    tr = est.run(ctrforce.simulated_tracker_log(sim, orientations=False), shapes=SHAPE_SAMPLES)
    shape_err = [
        np.mean(tracking.errors_along(sh.s, sh.positions, sim[j].truth, BACKBONE)) / sim[j].q.beta[0]
        for j, sh in zip(tr.shape_rows, tr.shapes)
    ]
    score = tracking.score(sim, tr, skip=task["skip"])
    ident = tr.weakest_singular_value[task["skip"] :]
    ident = ident[ident > 0]
    cov = score.get("coverage", [math.nan] * 3)
    out = {
        "tip_error_pct": score["tip_error_pct"],
        "force_error_pct": score["force_error_pct"],
        "lateral_error_pct": score["lateral_error_of_force_pct"],
        "shape_error_pct": 100 * float(np.mean(shape_err)),
        "identifiability": float(np.median(ident)) if len(ident) else math.nan,
        "coverage_x": cov[0],
        "coverage_y": cov[1],
        "coverage_z": cov[2],
        "no_equilibrium": int(score["status"].get(str(ctrforce.SampleStatus.NoEquilibrium), 0)),
        "location_error_mm": score.get("location_error_mm", math.nan),
        "location_coverage": score.get("location_coverage", math.nan),
    }
    F = tr.resultant_force
    sd = tr.resultant_force_std if tr.error_bars else np.full((len(sim), 3), math.nan)
    tip_error = np.linalg.norm(tr.tip - np.array([s.true_tip for s in sim]), axis=1)
    rows = []
    for j, s in enumerate(sim):
        w = tr.weakest_singular_value[j]
        rows.append(
            {
                "sample": j,
                "t": float(s.t),
                "status": str(tr.status[j]).split(".")[-1],
                "fx": float(F[j, 0]),
                "fy": float(F[j, 1]),
                "fz": float(F[j, 2]),
                "std_fx": float(sd[j, 0]),
                "std_fy": float(sd[j, 1]),
                "std_fz": float(sd[j, 2]),
                "true_fx": float(s.true_force[0]),
                "true_fy": float(s.true_force[1]),
                "true_fz": float(s.true_force[2]),
                "tip_error_m": float(tip_error[j]),
                "identifiability": float(w) if w > 0 else math.nan,
            }
        )
    return out, rows


def median_finite(v):
    """Median of the finite values of v (NaN when there are none)."""
    v = [x for x in v if x is not None and not math.isnan(x)]
    return float(np.median(v)) if v else math.nan
