// ctrforce — file formats: robot, options and scenario TOML in; tracker logs in; estimates,
// simulated logs and shapes out. One header per format under io/; they depend on data types
// only, never on the solvers.
#pragma once

#include "ctrforce/io/csv_columns.hpp"
#include "ctrforce/io/estimates_csv.hpp"
#include "ctrforce/io/lists.hpp"
#include "ctrforce/io/options_reference.hpp"
#include "ctrforce/io/options_toml.hpp"
#include "ctrforce/io/robot_toml.hpp"
#include "ctrforce/io/scenario_toml.hpp"
#include "ctrforce/io/shape_csv.hpp"
#include "ctrforce/io/simulated_log.hpp"
#include "ctrforce/io/toml.hpp"
#include "ctrforce/io/tracker_log.hpp"
#include "ctrforce/io/tracker_toml.hpp"
