"""Workspace sweeps (``ctrforce sweep``): the configurations a lab drives the robot through to
calibrate it, and, for planning and tests, what a tracker would record there for a given
"true" robot, tracker frame and sensor offset.

Default actuator limits: every alpha_i in [-pi, pi); the outermost tube's exterior length
between half and all of its curved length, each inner tube extending beyond the next outer one
by between half and all of its own curved length (clipped to the tube's length): the curved
parts are exercised, the straight parts stay behind the base.
"""

from __future__ import annotations

import math

import numpy as np

from . import _core
from .calibration import CalibrationError


def default_limits(robot):
    """((n, 2) alpha limits rad, (n, 2) beta limits m), from the module doc."""
    n = robot.tube_count
    alpha = np.tile([-math.pi, math.pi], (n, 1))
    beta = np.zeros((n, 2))
    lo = hi = 0.0
    for i in reversed(range(n)):
        t = robot.tubes[i]
        lo, hi = lo + 0.5 * t.curved_length, min(t.length, hi + t.curved_length)
        beta[i] = lo, hi
    return alpha, beta


def configurations(robot, count, grid=False, seed=0, alpha_limits=None, beta_limits=None):
    """(N, 2n) actuations [alpha; beta] within the limits (model conventions), random (uniform,
    redrawn until beta_1 >= beta_2 >= ... holds) or a full grid of ceil(count^(1/2n)) values
    per actuator (only the ordered points; N may differ from count)."""
    n = robot.tube_count
    a_def, b_def = default_limits(robot)
    A = np.asarray(alpha_limits if alpha_limits is not None else a_def, float).reshape(n, 2)
    B = np.asarray(beta_limits if beta_limits is not None else b_def, float).reshape(n, 2)
    for i in range(n):
        if not (A[i, 0] <= A[i, 1] and 0 < B[i, 0] <= B[i, 1] <= robot.tubes[i].length * (1 + 1e-12)):
            raise CalibrationError(
                f"tube {i + 1}: limits alpha {A[i].tolist()} rad, beta {B[i].tolist()} m are empty or outside "
                f"(0, {robot.tubes[i].length:g}] m"
            )
    if count < 1:
        raise CalibrationError(f"--count {count}: need at least one configuration")
    if grid:
        k = max(2, math.ceil(count ** (1.0 / (2 * n))))
        axes = [np.linspace(A[i, 0], A[i, 1], k, endpoint=A[i, 1] - A[i, 0] < 2 * math.pi - 1e-9) for i in range(n)]
        axes += [np.linspace(B[i, 0], B[i, 1], k) for i in range(n)]
        mesh = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 2 * n)
        ok = np.all(mesh[:, n : 2 * n - 1] >= mesh[:, n + 1 :], axis=1) if n > 1 else np.ones(len(mesh), bool)
        out = mesh[ok]
    else:
        rng = np.random.default_rng(seed)
        rows = []
        tries = 0
        while len(rows) < count:
            tries += 1
            if tries > 1000 * count:
                raise CalibrationError("the beta limits leave (almost) no ordered configuration")
            q = np.concatenate([rng.uniform(A[:, 0], A[:, 1]), rng.uniform(B[:, 0], B[:, 1])])
            if n == 1 or np.all(q[n : 2 * n - 1] >= q[n + 1 :]):
                rows.append(q)
        out = np.array(rows)
    if len(out) == 0:
        raise CalibrationError("the grid has no ordered configuration (beta_1 >= beta_2 >= ...)")
    return out


def simulate(robot, q, sensors=None, tracker=None, noise_rms_3d=0.0, seed=0, tip_force=None, dt=0.1):
    """What a tracker records at the configurations q (N, 2n, model conventions) of the "true"
    robot: Cosserat on its stable branch, the tracked points (sensor offsets of `tracker`) in the
    tracker frame and units, Gaussian noise of 3-D RMS `noise_rms_3d` m per sensor, the encoders' readings
    (model actuation minus the tracker's encoder zeros), all in C++ (``simulate_sweep``, the
    simulator's noise and sensing model). Returns the log as CSV text with the
    columns of a tracker log plus ``load_f*`` (with tip_force) and ``true_x_k..`` (noise-free,
    same frame and units). Raises ConvergenceError naming the configuration with no stable
    equilibrium."""
    frame = tracker if tracker is not None else _core.TrackerFrame()
    fractions = list(sensors) if sensors is not None else list(robot.sensor_fractions)
    if not fractions:
        raise CalibrationError("no sensors: give sensors (fractions of beta_1) or [[sensor]] entries in the robot file")
    ns = len(fractions)
    if len(frame.sensor_offsets_m) not in (0, ns):
        raise CalibrationError(f"tracker: {len(frame.sensor_offsets_m)} [[sensor]] offsets for {ns} sensor(s)")
    if not 0 <= seed < 2**32:
        raise CalibrationError(f"seed {seed}: expected an integer in [0, 2^32)")
    opt = _core.CosseratOptions()
    opt.relative_tolerance, opt.absolute_tolerance, opt.residual_tolerance = 1e-10, 1e-12, 1e-9
    f = None if tip_force is None else np.asarray(tip_force, float).reshape(3)
    q = np.asarray(q, float)
    encoders, measured, truth = _core.simulate_sweep(robot, q, fractions, frame, noise_rms_3d, seed, f, opt)
    extra = {f"true_{c}_{k + 1}": truth[:, k, i] for k in range(ns) for i, c in enumerate("xyz")}
    loads = None if f is None else np.tile(f, (len(q), 1))
    log = _core.TrackerLog(dt * np.arange(len(q)), encoders, measured, loads=loads, extra=extra, source="sweep")
    return log.to_csv()
