// ctrforce — the model's conventions that every part shares (docs/design.md §1):
//   core/config.hpp         how definitions are compiled (inline, or compiled once)
//   core/errors.hpp         error types (bad input, solver failures) with their context
//   core/robot.hpp          tubes, the robot, its actuation and sections
//   core/loads.hpp          external loads: point forces, uniform distributed forces
//   core/backbone.hpp       a sampled backbone read at arc lengths
//   core/tracker_frame.hpp  the tracker's frame, units, encoder zeros and sensor offsets
//   core/tracker_sample.hpp one tracker sample: time, actuation, measured sensors
//   core/version.hpp        the library version
#pragma once

#include "ctrforce/core/backbone.hpp"
#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"
#include "ctrforce/core/loads.hpp"
#include "ctrforce/core/robot.hpp"
#include "ctrforce/core/tracker_frame.hpp"
#include "ctrforce/core/tracker_sample.hpp"
#include "ctrforce/core/version.hpp"
