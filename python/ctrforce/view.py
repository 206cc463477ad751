"""``ctrforce view``: a 3-D view of the estimated backbone, the measured sensor points and the
force arrows, with time plots of the forces (with their 1-sigma band where the estimator gives
one) and of the tip error, from a finished log + estimates or live from ``ctrforce live``.

The viewer is Rerun (rerun-sdk from PyPI): one package gives the 3-D scene, the time plots on
a shared timeline, a scrubbable recording (``--save view.rrd``, opened later with ``rerun
view.rrd``) and a live stream, with no notebook and no web stack of our own. Everything is in
the base frame, in metres; forces are drawn at ``--force-scale`` m per N.
"""

from __future__ import annotations

import math
import socket
import sys

import numpy as np

from . import _core, igtl
from ._csv import read_dicts


def _rr():
    try:
        import rerun as rr
    except ImportError:
        raise ValueError("ctrforce view needs rerun-sdk: pip install rerun-sdk") from None
    return rr


def _read_csv(path):
    return read_dicts(path)


def _num(row, key):
    v = row.get(key, "")
    return float(v) if v not in ("", None) else math.nan


def start(save=None, spawn=True, name="ctrforce"):
    """A Rerun recording: saved to `save` (.rrd), else shown in a spawned viewer."""
    rr = _rr()
    rr.init(name, spawn=False)
    if save:
        rr.save(str(save))
    elif spawn:
        rr.spawn()
    return rr


def log_sample(
    rr,
    t,
    forces,
    force_std=None,
    force_points=None,
    tip=None,
    backbone=None,
    measured=None,
    tip_error_mm=None,
    force_scale=0.5,
):
    """One sample at time t (s): forces (NF, 3) N, their std (NF, 3) or None, force_points (NF,
    3) m, tip (3,) m, backbone (N, 3) m, measured (NS, 3) m, tip error (mm)."""
    rr.set_time("t", duration=float(t))
    if backbone is not None:
        rr.log("scene/backbone", rr.LineStrips3D([np.asarray(backbone)], colors=[[40, 120, 220]]))
    if measured is not None:
        m = np.asarray(measured)
        m = m[np.all(np.isfinite(m), axis=1)]
        rr.log("scene/measured", rr.Points3D(m, radii=0.0015, colors=[[230, 120, 20]]))
    if tip is not None:
        rr.log("scene/tip", rr.Points3D([tip], radii=0.002, colors=[[40, 120, 220]]))
    F = np.asarray(forces, float).reshape(-1, 3)
    if force_points is not None:
        rr.log(
            "scene/forces",
            rr.Arrows3D(origins=np.asarray(force_points), vectors=force_scale * F, colors=[[200, 30, 30]]),
        )
    for k, f in enumerate(F):
        for a, c in enumerate("xyz"):
            rr.log(f"plots/force_{k + 1}/f{c}", rr.Scalars(f[a]))
            if force_std is not None:
                s = np.asarray(force_std, float).reshape(-1, 3)[k, a]
                rr.log(f"plots/force_{k + 1}/f{c}_plus_sigma", rr.Scalars(f[a] + s))
                rr.log(f"plots/force_{k + 1}/f{c}_minus_sigma", rr.Scalars(f[a] - s))
    if tip_error_mm is not None and math.isfinite(tip_error_mm):
        rr.log("plots/tip_error_mm", rr.Scalars(tip_error_mm))


def from_files(log, estimates, shapes=None, tracker=None, forces=None, save=None, spawn=True, force_scale=0.5):
    """Record a finished run: the tracker log (measured points; its true_tip_* columns give the
    tip error), the estimates CSV, and optionally the --shape-out backbones, with the force
    locations `forces` (fractions of beta_1; default: the tip). Returns the samples logged."""
    rr = start(save, spawn)
    tracked, erows = _core.TrackerLog.read(str(log)), _read_csv(estimates)
    if tracked.rows != len(erows):
        raise ValueError(f"{log} has {tracked.rows} rows, {estimates} {len(erows)}: not the same run")
    frame = _core.load_tracker(tracker) if tracker else _core.TrackerFrame()
    nf = 0
    while f"fx_{nf + 1}" in erows[0]:
        nf += 1
    fractions = list(forces) if forces is not None else [1.0] * nf
    if len(fractions) != nf:
        raise ValueError(f"{estimates} has {nf} forces, --forces gives {len(fractions)} locations")
    has_std = "sfx_1" in erows[0]
    backbones = {}
    if shapes:
        for r in _read_csv(shapes):
            backbones.setdefault(r["t"], []).append([float(r[c]) for c in ("s", "x", "y", "z")])
    true_tip = [tracked.extra.get(f"true_tip_{c}") for c in "xyz"]
    true_tip = np.column_stack(true_tip) if all(c is not None for c in true_tip) else None
    for i, er in enumerate(erows):
        t = _num(er, "t")
        meas = np.asarray(frame.positions_to_base(tracked.positions[i]))
        F = np.array([[_num(er, f"f{c}_{k}") for c in "xyz"] for k in range(1, nf + 1)])
        S = np.array([[_num(er, f"sf{c}_{k}") for c in "xyz"] for k in range(1, nf + 1)]) if has_std else None
        tip = np.array([_num(er, f"tip_{c}") for c in "xyz"])
        err = None if true_tip is None else 1e3 * float(np.linalg.norm(tip - true_tip[i]))
        bb = np.array(backbones[er["t"]]) if er["t"] in backbones else None
        if bb is not None:
            at = [[np.interp(f * bb[-1, 0], bb[:, 0], bb[:, 1 + c]) for c in range(3)] for f in fractions]
        else:
            at = [tip] * nf if all(f == 1.0 for f in fractions) else None
        log_sample(rr, t, F, S, at, tip, None if bb is None else bb[:, 1:], meas, err, force_scale)
    rr.disconnect()
    return len(erows)


def from_live(address, save=None, spawn=True, force_scale=0.5, samples=None, say=print):
    """Follow ``ctrforce live --serve-port``: CtrTip, CtrForce<k> (metadata ForceN, ForceStdN)
    and CtrBackbone, converted back to metres. Stops after `samples` tips (None: until the
    server closes or Ctrl-C). Returns the samples logged."""
    rr = start(save, spawn)
    try:
        sock = socket.create_connection(address, timeout=5.0)
    except OSError as e:
        where = f"{address[0]}:{address[1]}"
        raise ValueError(
            f"--igtl {where}: cannot connect ({e.strerror or e}); is ctrforce live serving there?"
        ) from None
    sock.settimeout(0.5)
    say(f"ctrforce view: following {address[0]}:{address[1]}")
    got, forces, stds, points, backbone = 0, {}, {}, {}, None
    try:
        while samples is None or got < samples:
            try:
                msg = igtl.read_message(sock)
            except socket.timeout:
                continue
            except igtl.MalformedMessage as e:
                say(f"warning: malformed message skipped: {e}")
                continue
            if msg is None:
                break
            name = msg.device_name
            if name.startswith("CtrForce") and msg.message_type == "TRANSFORM":
                k = int(name[len("CtrForce") :])
                forces[k] = np.array([float(v) for v in msg.metadata.get("ForceN", "nan nan nan").split()])
                stds[k] = np.array([float(v) for v in msg.metadata.get("ForceStdN", "0 0 0").split()])
                points[k] = np.asarray(msg.matrix, float)[:3, 3] * 1e-3
            elif name == "CtrBackbone" and msg.message_type == "POLYDATA":
                backbone = np.asarray(msg.points, float) * 1e-3
            elif name == "CtrBaseToTracker":
                # the last message of a sample (ctrforce live sends it after the others)
                ks = sorted(forces)
                if not ks:
                    continue
                F = np.array([forces[k] for k in ks])
                log_sample(
                    rr,
                    msg.timestamp,
                    F,
                    np.array([stds[k] for k in ks]),
                    np.array([points[k] for k in ks]),
                    backbone[-1] if backbone is not None else None,
                    backbone,
                    None,
                    None,
                    force_scale,
                )
                got += 1
    finally:
        sock.close()
        rr.disconnect()
    return got


def main(args):
    """``ctrforce view`` (arguments from ctrforce.cli)."""
    if args.igtl:
        n = from_live(
            igtl.parse_address(args.igtl, "--igtl"),
            args.save,
            not args.save,
            args.force_scale,
            args.samples,
            say=lambda line: print(line, file=sys.stderr, flush=True),
        )
    else:
        if not (args.log and args.estimates):
            raise ValueError("view needs --log and --estimates (a finished run), or --igtl host:port (ctrforce live)")
        forces = _core._parse_locations(args.forces, "--forces") if args.forces else None
        n = from_files(
            args.log,
            args.estimates,
            shapes=args.shapes,
            tracker=args.tracker,
            forces=forces,
            save=args.save,
            spawn=not args.save,
            force_scale=args.force_scale,
        )
    print(f"ctrforce view: {n} samples" + (f" written to {args.save}" if args.save else ""), file=sys.stderr)
    return 0
