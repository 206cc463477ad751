// ctrforce — simulating a robot: scenarios (actuation paths and load kinds), the Cosserat truth
// along a path with its stable branch, and the shape facade over the models:
//   simulation/scenario.hpp    a scenario: path, sensors, loads, noise
//   simulation/load_kinds.hpp  the scenario's load kinds (tip, mass, contact, distributed, ...)
//   simulation/branch.hpp      following the stable equilibrium branch along a path
//   simulation/simulate.hpp    simulate(robot, scenario): the truth and the tracker's readings
//   simulation/workspace_sweep.hpp  simulate_sweep: independent configurations as a tracker saw them
//   simulation/shape.hpp       one shape from any model (PCC, PCS, Cosserat) with its equilibria
//   simulation/paper.hpp       the paper's built-in robot and scenario
//   simulation/testing.hpp     the test kit: truth along any path, shape errors, references
//   simulation/metrics.hpp     scores of estimates against the truth (J_e, force errors, coverage)
#pragma once

#include "ctrforce/simulation/branch.hpp"
#include "ctrforce/simulation/load_kinds.hpp"
#include "ctrforce/simulation/metrics.hpp"
#include "ctrforce/simulation/paper.hpp"
#include "ctrforce/simulation/scenario.hpp"
#include "ctrforce/simulation/shape.hpp"
#include "ctrforce/simulation/simulate.hpp"
#include "ctrforce/simulation/workspace_sweep.hpp"
