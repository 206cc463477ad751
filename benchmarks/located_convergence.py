"""How a located contact near the base converges (BENCHMARKS.md, issue 27): the shipped
point-contact scenario with the contact moved to 0.3 of the length, the iekf at its defaults
with the contact starting at the tip (the default of --forces free) and at the middle; s / L and
|F| at a few samples.

    python benchmarks/located_convergence.py [ROOT]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import ctrforce

ROWS = [0, 1, 2, 5, 10, 20, 50, 100, 200, 399]


def main(root):
    robot = ctrforce.load_robot(str(Path(root) / "robots" / "paper_table2.toml"))
    text = (Path(root) / "scenarios" / "tracking_point_contact.toml").read_text().replace("at = 0.55", "at = 0.3")
    scenario = ctrforce.parse_scenario_toml(text, "tracking_point_contact at 0.3")
    sim = ctrforce.simulate(robot, scenario)
    log = ctrforce.simulated_tracker_log(sim)
    L = np.array([s.q.beta[0] for s in sim])[ROWS]
    print("| start | " + " | ".join(f"sample {k}" for k in ROWS) + " |")
    print("|---" * (len(ROWS) + 1) + "|")
    for start in (1.0, 0.5):
        o = ctrforce.ObserverOptions()
        o.set("locate_forces", True)
        tr = ctrforce.Estimator(robot, [start], list(scenario.sensors), o).run(log)
        s = tr.locations[ROWS, 0] / L
        f = 1e3 * np.linalg.norm(tr.forces[ROWS, 0], axis=1)
        print(f"| {start:g} | " + " | ".join(f"{a:.2f}, {b:.0f} mN" for a, b in zip(s, f)) + " |")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else Path(__file__).resolve().parents[1])
