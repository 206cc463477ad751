// ctrforce — umbrella header: the whole library, one umbrella per folder. The layers, each
// including only those before it: core, schema, solver, pcs, cosserat, estimator, simulation, io.
#pragma once

#include "ctrforce/core.hpp"
#include "ctrforce/cosserat.hpp"
#include "ctrforce/estimator.hpp"
#include "ctrforce/io.hpp"
#include "ctrforce/pcs.hpp"
#include "ctrforce/schema/options.hpp"
#include "ctrforce/simulation.hpp"
#include "ctrforce/solver.hpp"
