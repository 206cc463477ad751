"""The contact prior of located loads (``contact_friction``, BENCHMARKS.md, issue 27): the
shipped located-load scenarios on the Table 2 robot, three sensors at k/3 (fifteen at k/15 for
``tracking_moving_distributed_15``), 0.5 mm, each simulated with five noise seeds; the iekf at
its defaults with one located contact (``--forces free``) and one patch (``--forces patch``),
with the prior (the default, 0.3) and without it (``contact_friction = 0``). Resultant error
as the tracking benchmark scores it (``tracking.score``), per seed and the median; the update's
median time per sample.

    python benchmarks/contact_prior.py [ROOT]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import ctrforce
from ctrforce import tracking

SCENARIOS = (
    "tracking_point_contact",
    "tracking_line_load",
    "tracking_point_contact_sliding",
    "tracking_moving_distributed_3",
    "tracking_moving_distributed_15",
)
SEEDS = (1, 2, 3, 4, 5)
ESTIMATORS = (("free", {"forces": [1.0], "locate_forces": True}), ("patch", {"line": -1}))


def runs(robot, name, root):
    """{(estimator, friction): (errors per seed, us per sample per seed)} of one scenario."""
    out = {}
    for seed in SEEDS:
        scenario = ctrforce.load_scenario(str(Path(root) / "scenarios" / f"{name}.toml"))
        scenario.noise_seed = seed
        sim = ctrforce.simulate(robot, scenario)
        for label, kind in ESTIMATORS:
            for friction in (0.3, 0.0):
                r = tracking.run(robot, scenario, "iekf", samples=sim, contact_friction=friction, **kind)
                errors, times = out.setdefault((label, friction), ([], []))
                errors.append(r["force_error_pct"])
                times.append(r["us_per_sample"])
    return out


def table(root):
    robot = ctrforce.load_robot(str(Path(root) / "robots" / "paper_table2.toml"))
    rows = [
        "| scenario | estimator | resultant error, prior (seeds 1-5) | median | without (seeds 1-5) | median "
        "| us/sample, prior / without |",
        "|---|---|---|---|---|---|---|",
    ]
    for name in SCENARIOS:
        r = runs(robot, name, root)
        for label, _ in ESTIMATORS:
            on, off = r[(label, 0.3)], r[(label, 0.0)]
            rows.append(
                f"| {name} | {label} | {' / '.join(f'{e:.1f}' for e in on[0])} | **{np.median(on[0]):.1f}** "
                f"| {' / '.join(f'{e:.1f}' for e in off[0])} | {np.median(off[0]):.1f} "
                f"| {np.median(on[1]):.0f} / {np.median(off[1]):.0f} |"
            )
    return "\n".join(rows)


if __name__ == "__main__":
    print(table(sys.argv[1] if len(sys.argv) > 1 else "."))
