"""One located contact (``--forces free``) under robot model error (BENCHMARKS.md, issue 27):
the shipped point-contact scenarios simulated with the truth's precurvatures or stiffnesses off,
the iekf given the nominal Table 2 robot at its defaults, and once more without the model-error
allowance (``model_uncertainty = 0``); then, at a 2 % precurvature error, the located estimator
against fixed locations (the true one, the tip, k/3).

    python benchmarks/located_mismatch.py [ROOT]
"""

from __future__ import annotations

import sys
from pathlib import Path

import ctrforce
from ctrforce import tracking
from ctrforce.calibration import modified_robot

SCENARIOS = ("tracking_point_contact", "tracking_point_contact_sliding")
TRUTHS = (("exact", 0.0), ("stiffness", 0.05), ("stiffness", 0.10), ("precurvature", 0.05), ("precurvature", 0.10))


def truth_robot(robot, kind, level):
    """The simulated robot: `kind` of every tube `level` (relative) off."""
    f = 1.0 + level
    if kind == "precurvature":
        return modified_robot(robot, precurvature=[t.precurvature * f for t in robot.tubes])
    if kind == "stiffness":
        return modified_robot(
            robot,
            youngs_modulus=[t.youngs_modulus * f for t in robot.tubes],
            shear_modulus=[t.shear_modulus * f for t in robot.tubes],
        )
    return robot


def cell(robot, scenario, sim):
    """'resultant / location / s coverage (s coverage without the allowance)'."""
    r = tracking.run(robot, scenario, "iekf", [1.0], samples=sim, locate_forces=True)
    bare = tracking.run(robot, scenario, "iekf", [1.0], samples=sim, locate_forces=True, model_uncertainty=0.0)
    return (
        f"{r['force_error_pct']:.1f} % / {r['location_error_mm']:.1f} mm / "
        f"{100 * r['location_coverage']:.0f} % ({100 * bare['location_coverage']:.0f} %)"
    )


def main(root):
    robot = ctrforce.load_robot(str(Path(root) / "robots" / "paper_table2.toml"))
    scenarios = [ctrforce.load_scenario(str(Path(root) / "scenarios" / f"{n}.toml")) for n in SCENARIOS]
    print("| truth | " + " | ".join(SCENARIOS) + " |")
    print("|---" * (len(SCENARIOS) + 1) + "|")
    for kind, level in TRUTHS:
        truth = truth_robot(robot, kind, level)
        cells = [cell(robot, sc, ctrforce.simulate(truth, sc)) for sc in scenarios]
        label = kind if kind == "exact" else f"{kind} +{100 * level:.0f} %"
        print(f"| {label} | " + " | ".join(cells) + " |", flush=True)
    sc = scenarios[0]
    sim = ctrforce.simulate(truth_robot(robot, "precurvature", 0.02), sc)
    print("\n| precurvature +2 %, point contact | resultant error | tip error (% beta_1) |\n|---|---|---|")
    layouts = (("free (located)", [1.0], True), ("told 0.55", [0.55], False), ("tip", [1.0], False))
    for label, forces, locate in layouts + (("k/3", [1 / 3, 2 / 3, 1.0], False),):
        r = tracking.run(robot, sc, "iekf", forces, samples=sim, locate_forces=locate)
        print(f"| {label} | {r['force_error_pct']:.1f} % | {r['tip_error_pct']:.3f} |", flush=True)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else Path(__file__).resolve().parents[1])
