"""The study spec (TOML): parsing and checks, with errors naming the file and the key."""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import pathlib

import numpy as np
import tomllib

import ctrforce

from .. import sweep, tracking
from .._csv import read_rows

KINDS = ("accuracy", "placement")
RANK_BY = {
    "force": ("force_error_pct", "median resultant force error (%)", 1),
    "shape": ("shape_error_pct", "median shape error (% of beta_1)", 1),
    "identifiability": ("identifiability", "median identifiability (1/N, iekf)", -1),
}


class StudyError(ValueError):
    """A spec that cannot run: the message names the file and the key."""


# --- the spec --------------------------------------------------------------------------------

KEYS = {
    "": {
        "kind",
        "name",
        "robot",
        "seed",
        "samples",
        "dt",
        "skip",
        "configurations",
        "load",
        "sensors",
        "noise",
        "method",
        "placement",
        "tell_noise",
        "mismatch",
        "model_floor",
    },
    "configurations": {"source", "count", "file", "alpha_limits", "beta_limits"},
    "load": {"type", "magnitude", "direction", "draws", "s_begin", "s_end", "profiles", "at", "extents"},
    "mismatch": {"levels", "parameters"},
    "sensors": {"layouts"},
    "noise": {"levels_rms_3d", "seeds"},
    "placement": {"candidates", "sizes", "rank_by"},
    "load.magnitude": {"distribution", "low", "high", "mean", "std", "values"},
}
DISTRIBUTIONS = {
    "uniform": {"low", "high"},
    "loguniform": {"low", "high"},
    "normal": {"mean", "std"},
    "choice": {"values"},
}
# How a tip load varies over a run (scenario load types): held, switched on at 30 % of the run and
# off at 80 %, turning at 45 deg/s about the base z axis with a +-25 % magnitude ramp, or a
# Wiener process (sigma = 20 % of the magnitude per sqrt(s)) around the drawn force.
PROFILES = ("constant", "contact", "turning", "wiener")
MISMATCH_PARAMETERS = ("precurvature", "stiffness")


@dataclasses.dataclass
class Spec:
    """A parsed, checked study spec (``load_spec`` / ``parse_spec``). ``text``: the TOML as given."""

    source: str
    text: str
    kind: str
    name: str
    robot_path: str
    robot_toml: str
    seed: int
    samples: int
    dt: float
    skip: int
    configurations: np.ndarray  # (N, 2n) model actuation [alpha; beta]
    load_type: str
    magnitude: dict
    direction: object  # "lateral" | "oblique" | "sphere" | (3,) unit vector, or a tuple of them (one per draw)
    draws: int
    s_range: tuple
    layouts: list  # [[fraction, ...], ...]
    noise_levels: list  # m, 3-D RMS per sensor
    noise_seeds: int
    methods: list  # [(label, method, observer TOML text: method and the spec's options)]
    rank_by: str
    profiles: list = dataclasses.field(default_factory=lambda: ["constant"])
    # (parameter, relative error) of the simulated truth against the robot the methods are given
    mismatch: list = dataclasses.field(default_factory=lambda: [("none", 0.0)])
    tell_noise: bool = True  # the iekf is told the log's noise (False: nothing told, its defaults)
    # score each tip-load task's model floor (study/floor.py): the given robot's noise-free fit
    model_floor: bool = False
    # where the load acts, one grid axis: (s_begin, s_end) fractions of beta_1; a point load's
    # (at, at); a tip load's (1, 1)
    placements: list = dataclasses.field(default_factory=lambda: [(1.0, 1.0)])

    @property
    def run_count(self):
        return self.task_count * len(self.methods)

    @property
    def task_count(self):
        grid = len(self.configurations) * self.draws * len(self.layouts) * len(self.noise_levels) * self.noise_seeds
        return grid * len(self.profiles) * len(self.mismatch) * len(self.placements)


def load_spec(path):
    """Read and check a study spec; relative paths in it are relative to its folder."""
    p = pathlib.Path(path)
    try:
        text = p.read_text()
    except OSError as e:
        raise StudyError(f"{path}: cannot read ({e.strerror})") from None
    return parse_spec(text, str(path), p.resolve().parent)


class _Keys:
    """Typed reads of a spec's keys, errors naming the source and the key."""

    def __init__(self, doc, source):
        self.doc, self.source = doc, source

    def get(self, table, key, kind, default=None, where=None):
        d = self.doc.get(table, {}) if table else self.doc
        v = d.get(key, default)
        name = where or (f"{table}.{key}" if table else key)
        if v is None:
            raise StudyError(f"{self.source}: missing key '{name}'")
        if kind is float and isinstance(v, int) and not isinstance(v, bool):
            v = float(v)
        if kind is not None and not isinstance(v, kind) or isinstance(v, bool) and kind is not bool:
            raise StudyError(f"{self.source}: '{name}' = {v!r}: expected {getattr(kind, '__name__', kind)}")
        return v


def _document(text, source):
    """The spec's TOML, its tables and keys checked against the known ones."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise StudyError(f"{source}: {e}") from None
    _known(doc, "", source)
    for table in ("configurations", "load", "sensors", "noise", "placement", "mismatch"):
        if table in doc:
            if not isinstance(doc[table], dict):
                raise StudyError(f"{source}: [{table}] must be a table")
            _known(doc[table], table, source)
    return doc


def parse_spec(text, source="<spec>", base=None):
    """Parse and check a study spec from TOML text. Errors name ``source`` and the key."""
    doc = _document(text, source)
    base = pathlib.Path(base or ".")
    keys = _Keys(doc, source)
    kind = keys.get("", "kind", str, "accuracy")
    if kind not in KINDS:
        raise StudyError(f"{source}: kind = '{kind}': expected one of {', '.join(KINDS)}")
    robot_path = base / keys.get("", "robot", str)
    try:
        robot = ctrforce.load_robot(str(robot_path))
    except (ctrforce.InputError, OSError) as e:
        raise StudyError(f"{source}: robot: {e}") from None
    samples = keys.get("", "samples", int, 60)
    skip = keys.get("", "skip", int, tracking.SKIP)
    if not 0 <= skip < samples or samples > 100000:
        raise StudyError(f"{source}: samples = {samples}, skip = {skip}: need 0 <= skip < samples <= 100000")
    dt = keys.get("", "dt", float, 0.01)
    if not 0 < dt <= 3600:
        raise StudyError(f"{source}: dt = {dt}: expected a period in (0, 3600] s")
    seed = keys.get("", "seed", int, 0)
    configurations = _configurations(doc.get("configurations"), robot, seed, base, source)
    layouts, rank_by = _layouts(doc, kind, robot, source)
    levels, seeds = _noise(keys)
    return Spec(
        source=source,
        text=text,
        kind=kind,
        name=keys.get("", "name", str, pathlib.Path(source).stem),
        robot_path=str(robot_path),
        robot_toml=ctrforce.format_robot_toml(robot),
        seed=seed,
        samples=samples,
        dt=dt,
        skip=skip,
        configurations=configurations,
        layouts=layouts,
        noise_levels=levels,
        noise_seeds=seeds,
        methods=_methods(doc.get("method", [{"name": "iekf"}]), source),
        rank_by=rank_by,
        mismatch=_mismatch(doc.get("mismatch"), source),
        tell_noise=keys.get("", "tell_noise", bool, True),
        model_floor=_model_floor(keys),
        **_load(keys),
    )


def _model_floor(keys):
    """The spec's model_floor: its fit is SciPy's (ctrforce[study]), its load a tip load."""
    on = keys.get("", "model_floor", bool, False)
    if on:
        try:
            import scipy.optimize  # noqa: F401
        except ImportError:
            raise StudyError(f"{keys.source}: model_floor = true needs SciPy: pip install 'ctrforce[study]'") from None
        if keys.doc.get("load", {}).get("type", "tip") != "tip":
            raise StudyError(f'{keys.source}: model_floor = true: only for tip loads (load.type = "tip")')
    return on


def _load(keys):
    """The [load] table's fields of a Spec."""
    doc, source = keys.doc, keys.source
    load_type = keys.get("load", "type", str, "tip")
    if load_type not in ("tip", "point", "distributed"):
        raise StudyError(f"{source}: load.type = '{load_type}': expected tip, point or distributed")
    if "load" not in doc or "magnitude" not in doc["load"]:
        raise StudyError(
            f"{source}: missing key 'load.magnitude' (N for a tip or point load, N/m for a distributed one)"
        )
    draws = keys.get("load", "draws", int, 1)
    if draws < 1:
        raise StudyError(f"{source}: load.draws = {draws}: need at least 1")
    s_range = (keys.get("load", "s_begin", float, 0.0), keys.get("load", "s_end", float, 1.0))
    if not 0 <= s_range[0] < s_range[1] <= 1:
        raise StudyError(f"{source}: load.s_begin, s_end = {s_range}: need 0 <= s_begin < s_end <= 1")
    if load_type != "distributed" and ({"s_begin", "s_end", "extents"} & set(doc["load"])):
        raise StudyError(f'{source}: load.s_begin / s_end / extents: only for type = "distributed"')
    profiles = keys.get("load", "profiles", list, ["constant"])
    if not profiles or any(p not in PROFILES for p in profiles) or load_type != "tip" and profiles != ["constant"]:
        raise StudyError(
            f"{source}: load.profiles = {profiles!r}: expected a non-empty list of {', '.join(PROFILES)} "
            "(tip loads; a distributed load is constant)"
        )
    return {
        "load_type": load_type,
        "magnitude": _magnitude(doc["load"]["magnitude"], source),
        "direction": _direction(doc["load"].get("direction", "lateral"), source),
        "draws": draws,
        "s_range": s_range,
        "profiles": profiles,
        "placements": _placements(keys, load_type, s_range),
    }


def _placements(keys, load_type, s_range):
    """Where the load acts, one grid axis: a point load at each fraction of load.at, a
    distributed one over each [s_begin, s_end] of load.extents (or its s_begin, s_end)."""
    source, load = keys.source, keys.doc["load"]
    if load_type == "tip":
        if "at" in load:
            raise StudyError(f'{source}: load.at: only for type = "point" (a tip load is at 1)')
        return [(1.0, 1.0)]
    if load_type == "point":
        at = keys.get("load", "at", list, [1.0])
        if not at or not all(isinstance(a, (int, float)) and 0 < a <= 1 for a in at):
            raise StudyError(f"{source}: load.at = {at!r}: expected a non-empty list of fractions in (0, 1]")
        return [(float(a), float(a)) for a in at]
    if "at" in load:
        raise StudyError(f'{source}: load.at: only for type = "point" (a distributed load has extents)')
    if "extents" not in load:
        return [s_range]
    if "s_begin" in load or "s_end" in load:
        raise StudyError(f"{source}: load.extents and load.s_begin / s_end: give one of them")
    ext = keys.get("load", "extents", list)
    ok = bool(ext) and all(isinstance(e, list) and len(e) == 2 and 0 <= e[0] < e[1] <= 1 for e in ext)
    if not ok:
        raise StudyError(
            f"{source}: load.extents = {ext!r}: expected a list of [s_begin, s_end] with 0 <= s_begin < s_end <= 1"
        )
    return [(float(a), float(b)) for a, b in ext]


def _noise(keys):
    """(levels, seeds) of the [noise] table."""
    levels = keys.get("noise", "levels_rms_3d", list, [0.0])
    if not levels or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and 0 <= v <= 1 for v in levels):
        raise StudyError(
            f"{keys.source}: noise.levels_rms_3d = {levels!r}: expected a non-empty list of RMS errors in [0, 1] m"
        )
    seeds = keys.get("noise", "seeds", int, 1)
    if seeds < 1:
        raise StudyError(f"{keys.source}: noise.seeds = {seeds}: need at least 1")
    return [float(v) for v in levels], seeds


def _mismatch(m, source):
    """[("none", 0)] and (parameter, level) for every parameter and nonzero level of [mismatch]."""
    if m is None:
        return [("none", 0.0)]
    levels, params = m.get("levels", [0.0]), m.get("parameters", list(MISMATCH_PARAMETERS))
    if not isinstance(levels, list) or not all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and 0 <= v <= 0.5 for v in levels
    ):
        raise StudyError(f"{source}: mismatch.levels = {levels!r}: expected relative errors in [0, 0.5]")
    if not isinstance(params, list) or not params or any(p not in MISMATCH_PARAMETERS for p in params):
        raise StudyError(
            f"{source}: mismatch.parameters = {params!r}: expected a list of {', '.join(MISMATCH_PARAMETERS)}"
        )
    return [("none", 0.0)] + [(p, float(v)) for p in params for v in levels if v > 0]


def _known(d, table, source):
    allowed = KEYS[table]
    for k in d:
        if k not in allowed:
            where = f"[{table}]" if table else "the top level"
            raise StudyError(f"{source}: unknown key '{k}' in {where} (known: {', '.join(sorted(allowed))})")


def _configurations(d, robot, seed, base, source):
    d = d or {}
    src = d.get("source", "random")
    limits = {k: d.get(k) for k in ("alpha_limits", "beta_limits")}
    try:
        if src in ("random", "grid"):
            if "file" in d:
                raise StudyError(f'{source}: configurations.file: only with source = "file"')
            count = d.get("count")
            if not isinstance(count, int) or isinstance(count, bool) or count < 1:
                raise StudyError(f"{source}: configurations.count = {count!r}: expected a positive integer")
            return sweep.configurations(robot, count, grid=src == "grid", seed=seed, **limits)
        if src == "file":
            if "file" not in d:
                raise StudyError(f"{source}: configurations.file: missing (a CSV with alpha_1..,beta_1.. columns)")
            return _read_configurations(base / d["file"], robot)
    except ctrforce.CalibrationError as e:
        raise StudyError(f"{source}: configurations: {e}") from None
    raise StudyError(f"{source}: configurations.source = '{src}': expected random, grid or file")


def _read_configurations(path, robot):
    n = robot.tube_count
    cols = [f"alpha_{i}" for i in range(1, n + 1)] + [f"beta_{i}" for i in range(1, n + 1)]
    rows = read_rows(path, StudyError)
    head = [h.strip() for h in rows[0]]
    missing = [c for c in cols if c not in head]
    if missing:
        raise StudyError(f"{path}: line 1: missing column(s) {', '.join(missing)}")
    idx = [head.index(c) for c in cols]
    out = []
    for line, row in enumerate(rows[1:], start=2):
        if not any(x.strip() for x in row):
            continue
        try:
            q = np.array([float(row[i]) for i in idx])
        except (ValueError, IndexError):
            raise StudyError(f"{path}: line {line}: expected numbers in {', '.join(cols)}") from None
        try:
            ctrforce.Actuation(q[:n], q[n:]).validate(robot, f"{path}: line {line}")
        except ctrforce.InputError as e:
            raise StudyError(str(e)) from None
        out.append(q)
    if not out:
        raise StudyError(f"{path}: no configuration (an empty configuration set)")
    return np.array(out)


def _magnitude(m, source):
    where = f"{source}: load.magnitude"
    if isinstance(m, (int, float)) and not isinstance(m, bool):
        m = {"distribution": "choice", "values": [m]}
    if not isinstance(m, dict):
        raise StudyError(f"{where} = {m!r}: expected a number or a table {{distribution = ...}}")
    dist = m.get("distribution")
    if dist not in DISTRIBUTIONS:
        raise StudyError(f"{where}.distribution = {dist!r}: expected one of {', '.join(DISTRIBUTIONS)}")
    _known(m, "load.magnitude", source)
    need = DISTRIBUTIONS[dist]
    extra = set(m) - need - {"distribution"}
    if need - set(m) or extra:
        raise StudyError(f"{where}: distribution '{dist}' takes {', '.join(sorted(need))}")
    nums = {k: m[k] for k in need}
    if dist == "choice":
        v = nums["values"]
        if not isinstance(v, list) or not v or not all(isinstance(x, (int, float)) and x > 0 for x in v):
            raise StudyError(f"{where}.values = {v!r}: expected a non-empty list of magnitudes > 0")
        return {"distribution": dist, "values": [float(x) for x in v]}
    for k, v in nums.items():
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
            raise StudyError(f"{where}.{k} = {v!r}: expected a number")
    if dist in ("uniform", "loguniform") and not 0 < nums["low"] <= nums["high"]:
        raise StudyError(f"{where}: {dist} low = {nums['low']}, high = {nums['high']}: need 0 < low <= high")
    if dist == "normal" and not (nums["mean"] > 0 and nums["std"] >= 0):
        raise StudyError(f"{where}: normal mean = {nums['mean']}, std = {nums['std']}: need mean > 0, std >= 0")
    return {"distribution": dist} | {k: float(v) for k, v in nums.items()}


def _direction(d, source):
    if d in ("lateral", "oblique", "sphere"):
        return d
    if isinstance(d, list) and d and all(x in ("lateral", "oblique", "sphere") for x in d):
        return tuple(d)
    if isinstance(d, list) and len(d) == 3 and all(isinstance(x, (int, float)) for x in d):
        v = np.asarray(d, float)
        if np.linalg.norm(v) > 0:
            return v / np.linalg.norm(v)
    raise StudyError(
        f'{source}: load.direction = {d!r}: expected "lateral" (random, perpendicular to the base z axis), '
        '"oblique" (random, 45 deg from it), "sphere" (uniform over all directions), a list of those (one per '
        "load draw, in turn) or a nonzero [x, y, z]"
    )


def _fractions_ok(layout):
    return isinstance(layout, list) and layout and all(isinstance(f, (int, float)) and 0 < f <= 1 for f in layout)


def _layouts(doc, kind, robot, source):
    placement = doc.get("placement", {})
    rank_by = placement.get("rank_by", "force")
    if rank_by not in RANK_BY:
        raise StudyError(f"{source}: placement.rank_by = {rank_by!r}: expected one of {', '.join(RANK_BY)}")
    layouts = []
    if "sensors" in doc:
        ls = doc["sensors"].get("layouts")
        if not isinstance(ls, list) or not ls:
            raise StudyError(
                f"{source}: sensors.layouts = {ls!r}: expected a non-empty list of layouts [[f, ...], ...]"
            )
        for k, layout in enumerate(ls):
            if not _fractions_ok(layout):
                raise StudyError(f"{source}: sensors.layouts[{k}] = {layout!r}: expected fractions of beta_1 in (0, 1]")
            layouts.append(sorted(float(f) for f in layout))
    if placement.get("candidates") is not None or placement.get("sizes") is not None:
        cand, sizes = placement.get("candidates"), placement.get("sizes", [1])
        if not _fractions_ok(cand):
            raise StudyError(f"{source}: placement.candidates = {cand!r}: expected fractions of beta_1 in (0, 1]")
        if (
            not isinstance(sizes, list)
            or not sizes
            or not all(isinstance(s, int) and 1 <= s <= len(cand) for s in sizes)
        ):
            raise StudyError(f"{source}: placement.sizes = {sizes!r}: expected sensor counts in [1, {len(cand)}]")
        cand = sorted(set(float(f) for f in cand))
        for size in sizes:
            layouts += [list(c) for c in itertools.combinations(cand, size)]
    if kind == "placement" and len(layouts) < 2:
        raise StudyError(
            f"{source}: a placement study needs at least two layouts ([placement] candidates/sizes or sensors.layouts)"
        )
    if not layouts:
        fr = list(robot.sensor_fractions)
        if not fr:
            raise StudyError(
                f"{source}: no sensor layout: give sensors.layouts or [[sensor]] entries in the robot file"
            )
        layouts = [fr]
    seen, out = set(), []
    for layout in layouts:  # a layout given twice is run once
        if tuple(layout) not in seen:
            seen.add(tuple(layout))
            out.append(layout)
    return out, rank_by


def _methods(ms, source):
    if not isinstance(ms, list) or not ms:
        raise StudyError(f"{source}: [[method]]: expected one or more [[method]] tables")
    out, labels = [], set()
    for k, m in enumerate(ms):
        where = f"{source}: method[{k}]"
        if not isinstance(m, dict) or m.get("name") not in ("iekf", "kpcs"):
            raise StudyError(f"{where}: name = {m.get('name') if isinstance(m, dict) else m!r}: expected iekf or kpcs")
        label = m.get("label", m["name"])
        if not isinstance(label, str) or label in labels:
            raise StudyError(f'{where}: label {label!r}: each method needs its own label (label = "...")')
        labels.add(label)
        opts = {key: v for key, v in m.items() if key not in ("name", "label", "forces")}
        forces = _method_forces(m, where)
        if forces is not None and forces[1]:
            opts["locate_forces"] = True
        # The observer-file parser checks every option (names, types, ranges) with its own messages.
        toml = "\n".join([f'method = "{m["name"]}"'] + [f"{key} = {_toml_value(v)}" for key, v in opts.items()])
        try:
            observer, pcs = ctrforce._core.parse_observer_toml(toml, f"{source}: method[{k}]")
        except ctrforce.InputError as e:
            raise StudyError(str(e)) from None
        out.append((label, m["name"], MethodOptions(observer, pcs, "position_noise" in opts, forces)))
    return out


def _method_forces(m, where):
    """A [[method]]'s forces: None (the default: the tip for a tip load, the sensor layout's
    fractions otherwise) or (fractions, located, line) from "tip", N, [f1, ...], "free", "free:K",
    "line", "line:K" or "patch" (line: the basis functions of a line load, 0 for point forces, -1
    for a patch)."""
    if "forces" not in m:
        return None
    v = m["forces"]
    text = ",".join(repr(float(f)) for f in v) if isinstance(v, list) else str(v)
    try:
        fractions, located, line, patch = ctrforce._core._parse_force_locations(text, f"{where}: forces")
    except ctrforce.InputError as e:
        raise StudyError(str(e)) from None
    return (list(fractions), bool(located), -1 if patch else int(line))


@dataclasses.dataclass(frozen=True)
class MethodOptions:
    """A [[method]]'s estimator options, parsed and checked (they pickle to the workers)."""

    observer: object  # ctrforce.ObserverOptions
    pcs: object  # ctrforce.PcsOptions
    fixes_noise: bool  # the method sets position_noise (the iekf is then not told the log's)
    forces: tuple | None = None  # (fractions, located, line) from the method's forces key; None: the default


def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    return repr(v)
