// ctrforce — umbrella header.
#pragma once

#include "ctrforce/cosserat.hpp"
#include "ctrforce/demo.hpp"
#include "ctrforce/errors.hpp"
#include "ctrforce/io.hpp"
#include "ctrforce/loads.hpp"
#include "ctrforce/lyapunov.hpp"
#include "ctrforce/observer.hpp"
#include "ctrforce/pcs.hpp"
#include "ctrforce/robot.hpp"
#include "ctrforce/scenario.hpp"
#include "ctrforce/shape.hpp"
#include "ctrforce/simulate.hpp"
#include "ctrforce/version.hpp"
