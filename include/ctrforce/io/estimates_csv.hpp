// ctrforce — the estimates CSV: t, fx_k, fy_k, fz_k..., tip_x, tip_y, tip_z, residual.
#pragma once

#include <ostream>

#include "ctrforce/estimator/types.hpp"
#include "ctrforce/io/csv_columns.hpp"

namespace ctrforce {

inline CsvColumns<Estimate> estimate_columns(int forces) {
  CsvColumns<Estimate> c;
  c.add("t", [](const Estimate& e) { return e.t; });
  for (int k = 0; k < forces; ++k)
    c.add_xyz("f", "_" + std::to_string(k + 1), [k](const Estimate& e, int a) { return e.forces(a, k); });
  c.add_xyz("tip_", "", [](const Estimate& e, int a) { return e.tip(a); });
  c.add("residual", [](const Estimate& e) { return e.residual; });
  return c;
}

inline void write_estimates_header(std::ostream& os, int forces) { estimate_columns(forces).write_header(os); }

/// One row; builds the schema each call: in a loop, build estimate_columns() once.
inline void write_estimate_row(std::ostream& os, const Estimate& e) {
  estimate_columns(static_cast<int>(e.forces.cols())).write_row(os, e, 12);
}

}  // namespace ctrforce
