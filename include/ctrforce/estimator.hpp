// ctrforce — the KPCS stochastic model (paper eq. 11-16) and the switched observer (eq. 18,
// Theorem 3) that estimates contact forces and the shape from tracked backbone points.
//
// State x_u = [F; tau0] (forces at the force locations, world frame, N; proximal torsions,
// 1/m); q is measured. Measurements y = [tau_L; Y]: the pseudo-measurement tau_L = 0 and the
// sensor positions Y. Model (eq. 13-14): dF = Omega_F dW (Wiener forces, eq. 11-12),
// dtau0 = -gamma J_tautau^T Pi tau_L dt (Theorem 1). Linearised per mode (eq. 16):
//   A = [0, 0; Q J_tauF, Q J_tautau], Q = -gamma J_tautau^T Pi,   C = [J_tauF J_tautau; J_PF J_Ptau].
// Gain: L = W^-1 C^T from (A + theta I)^T W + W (A + theta I) = 2 C^T C (docs/design.md §3), so
// eig(A - L C) <= -theta. Sampled eq. 18 with the nonlinear innovation y - h(x):
//   x+ = x + (I - dt (A - L C))^-1 dt [f(x) + L (y - h(x))]
// (linearly implicit Euler: A-stable, so any theta * dt is stable). Modes switch every dwell
// time (paper) or when the state leaves its linearisation neighbourhood (option).
#pragma once

// The concept is split along its parts:
//   estimator/types.hpp          ObserverOptions, ObserverMode, Estimate
//   estimator/lyapunov.hpp       the Lyapunov solve for the observer gain
//   estimator/pcs_tracker.hpp    the PCS model along a stream (warm starts, continuation)
//   estimator/method.hpp         the interface of an estimation method
//   estimator/kpcs_mode.hpp      one mode: eq. 16 linearisation and its Lyapunov gain
//   estimator/kpcs_observer.hpp  the switched observer (eq. 18) as an estimation method
//   estimator/measurement.hpp    sensor readings (positions, coil axes) and the whitened residual
//   estimator/reduced_linearisation.hpp  the iekf's linear model with the torsion solve eliminated
//   estimator/noise_learner.hpp  the iekf's tracker noise and force intensity, learned online
//   estimator/model_error.hpp    the iekf error bars' allowance for model error (consider covariance)
//   estimator/force_prior.hpp    the iekf's F = 0 prior, faded where the sensors see
//   estimator/contact_prior.hpp  the iekf's friction bound on a located contact's force along the body
//   estimator/force_process.hpp  the iekf's process model (Wiener forces, optional rates)
//   estimator/innovation_gate.hpp  the iekf's innovation statistics and the gate on jumps
//   estimator/iekf_model.hpp     the PCS model as the iekf uses it (evaluations, linearisations)
//   estimator/map_solve.hpp      one sample's MAP problem and its Gauss-Newton minimisation
//   estimator/iekf_start_up.hpp  the first sample by continuation on the data
//   estimator/iekf.hpp           the iterated extended Kalman estimator as an estimation method
//   estimator/plausibility.hpp   warnings for implausible measurements (frame, units, jumps)
//   estimator/estimator.hpp      the streaming Estimator facade
//   estimator/session.hpp        an Estimator stepped through samples: plausibility, error context
//   estimator/trajectory.hpp     run_estimator, the one driver, and its Trajectory of estimates
#include "ctrforce/estimator/estimator.hpp"
#include "ctrforce/estimator/plausibility.hpp"
#include "ctrforce/estimator/session.hpp"
#include "ctrforce/estimator/trajectory.hpp"
