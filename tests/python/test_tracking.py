"""The tracking benchmark module (ctrforce.tracking) on a reduced shipped scenario, both methods,
with a different tracker-noise seed than the shipped logs (data the defaults were not chosen on)."""

import os
from pathlib import Path

import numpy as np
import pytest

import ctrforce
from ctrforce import tracking

ROOT = Path(os.environ.get("CTRFORCE_SOURCE_DIR", Path(__file__).resolve().parents[2]))


def simulated(name, samples, seed=None):
    """The Table 2 robot, a shipped scenario shortened to `samples` (noise seed `seed`) and its
    Cosserat truth."""
    robot = ctrforce.load_robot(str(ROOT / "robots" / "paper_table2.toml"))
    scenario = ctrforce.load_scenario(str(ROOT / "scenarios" / f"{name}.toml"))
    scenario.samples = samples
    if seed is not None:
        scenario.noise_seed = seed
    return robot, scenario, ctrforce.simulate(robot, scenario)


def test_iekf_follows_a_contact_the_observer_lags():
    robot, scenario, samples = simulated("tracking_contact_noisy", 300, 4242)
    noise = scenario.noise_rms_3d / np.sqrt(3)
    # Told the noise and that the model is exact (the log is of the estimator's robot): the
    # filter's own bands, without the 5 % model-error allowance of the defaults.
    iekf = tracking.run(robot, scenario, "iekf", samples=samples, position_noise=noise, model_uncertainty=0.0)
    kpcs = tracking.run(robot, scenario, "kpcs", samples=samples, position_noise=noise)
    assert iekf["settle_samples"][0] <= 10 < kpcs["settle_samples"][0]
    assert iekf["left_after_release_pct"][0] <= 10 < kpcs["left_after_release_pct"][0]
    assert iekf["tip_error_pct"] <= 0.3
    assert iekf["lateral_error_of_force_pct"] <= iekf["lateral_error_pct"] <= 10 < kpcs["lateral_error_pct"]
    # The target band of honest 1-sigma bars (55-85 %, 68 % ideal). A piecewise-constant contact
    # changes more slowly than the omega_F random walk assumes, so the bars run conservative:
    # held-out seeds give 74-88 %, so the upper edge can fail on another seed.
    assert all(0.55 <= c <= 0.85 for c in iekf["coverage"])
    assert "coverage" not in kpcs  # no error bars from the paper's observer
    assert iekf["status"][str(ctrforce.SampleStatus.Ok)] == 300


def test_moving_distributed_load_with_three_point_forces():
    robot, scenario, samples = simulated("tracking_moving_distributed_3", 120, 77)
    forces = [1 / 3, 2 / 3, 1.0]
    r = tracking.run(robot, scenario, "iekf", forces, samples=samples, **tracking.iekf_noise(scenario))
    assert r["tip_error_pct"] <= 0.3  # the shape is matched
    assert r["status"][str(ctrforce.SampleStatus.Ok)] == 120
    # Point forces represent the patch only up to equivalent force sets (paper sec. 5.5): the
    # resultant is weakly determined. The force scale prior keeps it bounded; without it, model
    # error drives the weakly seen directions far out.
    # A regression guard, not a target (58 % measured when it was set): below 100 % the
    # estimate beats a zero force, which scores exactly 100 %. The claim itself is the
    # comparison below, against the same run without the prior.
    assert r["force_error_pct"] < 75
    free = tracking.run(
        robot, scenario, "iekf", forces, samples=samples, force_prior_std=0.0, **tracking.iekf_noise(scenario)
    )
    assert free["force_error_pct"] > 5 * r["force_error_pct"]


def test_orientations_reach_the_estimator_and_are_checked():
    robot, scenario, samples = simulated("tracking_turning_6dof_noisy", 30)
    assert samples[0].measured_orientations.shape == (1, 4)
    est = ctrforce.Estimator(robot, [1.0], [1.0])
    s = samples[0]
    e = est.update(s.t, s.q, s.measured, s.measured_orientations)
    assert np.isfinite(e.forces).all()
    for bad in (np.zeros(4), np.zeros((2, 4)), np.zeros((1, 3))):
        try:
            est.update(s.t, s.q, s.measured, bad)
        except ctrforce.InputError as err:
            assert "orientations: expected an array of shape (1, 4)" in str(err)
        else:
            raise AssertionError(f"accepted orientations of shape {bad.shape}")
    try:
        est.update(s.t, s.q, s.measured, 2 * s.measured_orientations)
    except ctrforce.InputError as err:
        assert "quaternion (qw, qx, qy, qz) has norm 2" in str(err)
    else:
        raise AssertionError("accepted a quaternion of norm 2")


def test_run_takes_orientations_like_update():
    robot, scenario, samples = simulated("tracking_turning_6dof_noisy", 25)
    run = ctrforce.Estimator(robot, [1.0], [1.0]).run(ctrforce.simulated_tracker_log(samples))
    est = ctrforce.Estimator(robot, [1.0], [1.0])
    one = [est.update(s.t, s.q, s.measured, s.measured_orientations) for s in samples]
    assert np.array_equal(run.forces, np.array([e.forces for e in one]))
    assert np.array_equal(run.resultant_force_std, np.array([e.resultant_force_std for e in one]))
    plain = ctrforce.Estimator(robot, [1.0], [1.0]).run(ctrforce.simulated_tracker_log(samples, orientations=False))
    assert not np.array_equal(plain.forces, run.forces)  # the coil axis entered
    log = ctrforce.simulated_tracker_log(samples)
    with pytest.raises(ctrforce.InputError, match=r"orientations: expected an array of shape \(25, 1, 4\)"):
        ctrforce.TrackerLog(log.t, log.q, log.positions, log.orientations[:, :, :3])


# Configurations of the Table 2 robot (q = [alpha; beta]) and lateral tip loads at which the
# iekf, started force-free on a log already in contact, locked onto a large axial force on
# another equilibrium branch (tip errors of 5-50 mm for the rest of the log) before its start-up
# continuation: found by studies/accuracy_table2.toml (ctrforce study).
IN_CONTACT_FROM_THE_START = [
    ([0.1009619, -2.4135875, 0.775909, 0.1776683, 0.0806502, 0.0479324], [-0.03152, 0.01342, 0.0]),
    ([0.5839656, -1.5073522, 2.1355386, 0.1509496, 0.0755444, 0.0438258], [-0.03802, -0.00538, 0.0]),
    ([-2.2121711, 2.0082739, 1.1516256, 0.1787097, 0.0595808, 0.0450591], [0.03632, 0.01109, 0.0]),
]


def test_iekf_starting_in_contact_finds_the_force():
    robot = ctrforce.load_robot(str(ROOT / "robots" / "paper_table2.toml"))
    for q, force in IN_CONTACT_FROM_THE_START:
        scenario = ctrforce.parse_scenario_toml(
            f'name = "hold"\nsamples = 40\ndt = 0.01\nsensors = [1.0]\nnoise_rms_3d = 0.0\n'
            f'[path]\nwaypoints = [{q}, {q}]\n[[load]]\ntype = "tip"\nforce = {force}\n',
            "hold in contact",
        )
        samples = ctrforce.simulate(robot, scenario)
        tip0 = ctrforce.shape(robot, samples[0].q).tip
        assert np.linalg.norm(samples[0].true_tip - tip0) > 0.02  # the log starts > 20 mm from force-free
        r = tracking.run(robot, scenario, "iekf", samples=samples, position_noise=1e-5)
        assert r["force_error_pct"] < 5 and r["tip_error_pct"] < 0.1, (q, r)


def test_a_method_name_is_checked_not_defaulted():
    robot, scenario, samples = simulated("tracking_contact_noisy", 3)
    for method, expected in (("iekf", ctrforce.EstimatorMethod.Iekf), ("kpcs", ctrforce.EstimatorMethod.Kpcs)):
        opt = ctrforce.ObserverOptions()
        opt.set_choice("method", method)
        assert opt.method == expected
    # A typo used to run kpcs silently (tracking.estimate, report.options_for).
    with pytest.raises(ctrforce.InputError, match=r"^method: 'IEKF' is not one of iekf, kpcs$"):
        tracking.estimate(robot, scenario, samples, method="IEKF")
    from ctrforce import report

    with pytest.raises(ctrforce.InputError, match="'ekf' is not one of iekf, kpcs"):
        report.options_for("ekf")
    with pytest.raises(ctrforce.InputError, match="'iterations' is not a choice option"):
        ctrforce.ObserverOptions().set_choice("iterations", "iekf")


def test_the_learned_noise_levels_are_reported():
    """Estimate.position_noise (per sensor) and omega_F: learned at the defaults, from the 1 mm and
    0.02 N/sqrt(s) start toward the log's 0.29 mm per coordinate; held when given; none for kpcs."""
    robot, scenario, samples = simulated("tracking_contact_noisy", 200, 77)
    est = ctrforce.Estimator(robot, [1.0], [1.0], ctrforce.ObserverOptions())
    first, *_, last = [est.update(s.t, s.q, s.measured) for s in samples]
    assert first.position_noise.shape == (1,) and first.position_noise[0] == 1e-3 and first.omega_F == 0.02
    assert abs(last.position_noise[0] - 0.5e-3 / np.sqrt(3)) < 0.25 * 0.5e-3 / np.sqrt(3)
    assert 0 < last.omega_F < 0.02
    opt = ctrforce.ObserverOptions()
    opt.position_noise, opt.omega_F = 0.4e-3, 0.03
    told = ctrforce.Estimator(robot, [1.0], [1.0], opt)
    e = [told.update(s.t, s.q, s.measured) for s in samples[:20]][-1]
    assert e.position_noise[0] == 0.4e-3 and e.omega_F == 0.03
    opt = ctrforce.ObserverOptions()
    opt.set_choice("method", "kpcs")
    k = ctrforce.Estimator(robot, [1.0], [1.0], opt).update(samples[0].t, samples[0].q, samples[0].measured)
    assert k.position_noise.shape == (0,) and k.omega_F == 0


def test_the_noise_is_learned_where_every_sample_relinearises():
    """The experiment analogue's path 3 (Table 1 robot, precurvatures +5 %, 20 g, 0.5 mm): its
    updates re-linearise at every sample, and the learned noise must still enter (it stayed at
    the 1 mm start when only a new linearisation from the last sample's noise took it)."""
    from ctrforce import report

    robot = ctrforce.load_robot(str(ROOT / "robots" / "paper_table1.toml"))
    samples = ctrforce.simulate(report.perturbed(robot, 1.05), report.experiment_scenario(ROOT, 3, 20, False))
    est = ctrforce.Estimator(robot, [1.0], [1.0], ctrforce.ObserverOptions())
    last = [est.update(s.t, s.q, s.measured) for s in samples][-1]
    assert abs(last.position_noise[0] - 0.5e-3 / np.sqrt(3)) < 0.25 * 0.5e-3 / np.sqrt(3), last.position_noise
