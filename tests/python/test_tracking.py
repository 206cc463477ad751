"""The tracking benchmark module (ctrforce.tracking) on a reduced shipped scenario, both methods,
with a different tracker-noise seed than the shipped logs (data the defaults were not chosen on)."""

import os
from pathlib import Path

import numpy as np

import ctrforce
from ctrforce import tracking

ROOT = Path(os.environ.get("CTRFORCE_SOURCE_DIR", Path(__file__).resolve().parents[2]))


def test_iekf_follows_a_contact_the_observer_lags():
    robot = ctrforce.load_robot(str(ROOT / "robots" / "paper_table2.toml"))
    scenario = ctrforce.load_scenario(str(ROOT / "scenarios" / "tracking_contact_noisy.toml"))
    scenario.samples = 300
    scenario.noise_seed = 4242
    samples = ctrforce.simulate(robot, scenario)
    noise = scenario.noise_rms / np.sqrt(3)
    iekf = tracking.run(robot, scenario, "iekf", samples=samples, position_noise=noise)
    kpcs = tracking.run(robot, scenario, "kpcs", samples=samples, position_noise=noise)
    assert iekf["settle_samples"][0] <= 10 < kpcs["settle_samples"][0]
    assert iekf["left_after_release_pct"][0] <= 10 < kpcs["left_after_release_pct"][0]
    assert iekf["tip_error_pct"] <= 0.3
    assert iekf["lateral_error_pct"] <= 10 < kpcs["lateral_error_pct"]
    # Held-out seeds give 74-88 %: a piecewise-constant contact changes more slowly than the
    # omega_F random walk assumes, so the bars run conservative here (55-80 % on the shipped seed).
    assert all(0.55 <= c <= 0.90 for c in iekf["coverage"])
    assert "coverage" not in kpcs  # no error bars from the paper's observer
    assert iekf["status"][str(ctrforce.SampleStatus.Ok)] == 300
