// ctrforce — shape CSV out: `s,x,y,z`, and the long form `t,s,x,y,z` of estimated backbones.
#pragma once

#include <iomanip>
#include <ostream>

#include <Eigen/Core>

#include "ctrforce/core/config.hpp"

namespace ctrforce {

/// Long-form shapes (`t,s,x,y,z`), one block of rows per sample: s (N), positions (3, N).
CTRFORCE_INLINE void write_shape_rows(std::ostream& os, double t, const Eigen::VectorXd& s, const Eigen::Matrix3Xd& p);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_SHAPE_CSV)
CTRFORCE_INLINE void write_shape_rows(std::ostream& os, double t, const Eigen::VectorXd& s, const Eigen::Matrix3Xd& p) {
  os << std::setprecision(12);
  for (Eigen::Index k = 0; k < s.size(); ++k)
    os << t << ',' << s(k) << ',' << p(0, k) << ',' << p(1, k) << ',' << p(2, k) << '\n';
}
#endif

/// Shape CSV: `s,x,y,z`, from s (N) and positions (3, N).
CTRFORCE_INLINE void write_shape_csv(std::ostream& os, const Eigen::VectorXd& s, const Eigen::Matrix3Xd& p);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_SHAPE_CSV)
CTRFORCE_INLINE void write_shape_csv(std::ostream& os, const Eigen::VectorXd& s, const Eigen::Matrix3Xd& p) {
  os << "s,x,y,z\n" << std::setprecision(12);
  for (Eigen::Index k = 0; k < s.size(); ++k) os << s(k) << ',' << p(0, k) << ',' << p(1, k) << ',' << p(2, k) << '\n';
}
#endif

}  // namespace ctrforce
