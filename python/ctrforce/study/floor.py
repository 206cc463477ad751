"""The model's floor of a run: the force error of the best fit any estimator could make with the
robot it is given, on the tracker's noise-free view of the simulated truth.

At a scored sample the floor fits the given robot's PCS model to the true sensor positions by
least squares over the tip force (SciPy's trust-region least squares, with the PCS model's
total Jacobian from the core), started at the true force so that it finds the fit nearest the
truth. Its force error (same figure as the runs', ``metrics.force_error_of_rms_force``) is what
the model itself costs: the PCS discretisation against Cosserat and, on a mismatched task, the
robot's parameter errors. A precurvature 5 % off moves the fit along the tip axis by a force
that does not scale with the load, so on a small load no estimator given the nominal robot can
come closer than this; a stiffness off by e scales every fitted force by 1 / (1 + e).
"""

from __future__ import annotations

import math

import numpy as np

import ctrforce

FLOOR_EVERY = 8  # fit every 8th scored sample: the floor of a run changes slowly along it
_MM = 1e3  # residuals in mm, forces scaled by 10 mN: a well-scaled problem for the fit
_FAILED_MM = 1e3  # the residual of a force at which the PCS model finds no equilibrium
_REACHED_MM = 1.0  # a fit this close (RMS) reproduces the true positions; farther, no floor there
_EVALUATIONS = 20
# Farther than this (RMS) at the true force, the given robot is in another regime than the truth
# (near a loss of equilibrium, another branch): no fit is tried there, where a failing PCS solve
# can take seconds.
_REGIME_MM = 10.0
_UNREACHED = 2  # fits that miss the true positions before the run has no floor (NaN)


def _fit(model, sample, least_squares):
    """The tip force (N) whose PCS sensor positions fit the sample's true ones, and the RMS
    residual (mm); started at the true force."""
    tau = [None]

    def residual(F):
        try:
            st, tau[0] = model.solve(sample.q, F, tau[0])
        except ctrforce.ConvergenceError:
            tau[0] = None
            return np.full(np.size(sample.true_sensors), _FAILED_MM)
        return (np.asarray(st.sensor_points) - np.asarray(sample.true_sensors)).ravel() * _MM

    def jacobian(F):
        if tau[0] is None:
            residual(F)
        if tau[0] is None:
            return np.zeros((np.size(sample.true_sensors), 3))
        J = model.jacobians(sample.q, F, tau[0])
        # the total derivative with the distal torsions held at zero (the torsion BVP solved)
        return (J.J_PF - J.J_Ptau @ np.linalg.solve(J.J_tautau, J.J_tauF)) * _MM

    F0 = np.asarray(sample.true_force, float)
    if not np.sqrt(np.mean(residual(F0) ** 2)) < _REGIME_MM:
        return F0, math.inf
    sol = least_squares(residual, F0, jac=jacobian, x_scale=0.01, max_nfev=_EVALUATIONS)
    return sol.x, float(np.sqrt(np.mean(sol.fun**2)))


def floor_force_error_pct(robot, samples, layout, skip, every=FLOOR_EVERY):
    """The floor of one tip-load run (%): the force error of the given robot's noise-free fit,
    over every ``every``-th sample from ``skip`` on that has a load. With one sensor the fit is
    exact; with more it is the least-squares one, equal weights per sensor. NaN where no fit
    comes within 1 mm RMS of the true positions at two samples, or the given robot at the true
    force is 10 mm RMS or more from them (it cannot take the true shape, e.g. near a loss of
    equilibrium), or no sample has a load."""
    from scipy.optimize import least_squares  # the study's optional dependency, as calibrate's

    model = ctrforce.PcsModel(robot, [1.0], list(layout))
    n = len(samples)
    F = np.zeros((n, 3))
    Ft = np.array([s.true_force for s in samples])
    use = np.zeros(n, bool)
    missed = 0
    for j in range(skip, n, every):
        if not np.linalg.norm(Ft[j]) > 0:
            continue
        F[j], rms_mm = _fit(model, samples[j], least_squares)
        use[j] = rms_mm < _REACHED_MM
        missed += not use[j]
        if missed >= _UNREACHED:
            return math.nan
    if not use.any():
        return math.nan
    return 100 * ctrforce.metrics.force_error_of_rms_force(F, Ft, use)
