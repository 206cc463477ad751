// ctrforce — the estimator over a stream of tracker samples: what every run of it needs besides
// the estimate (the plausibility checks of the measurements, errors naming the log and line).
// `ctrforce estimate`, `ctrforce live` and run_estimator (estimator/trajectory.hpp) step
// through one session.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"
#include "ctrforce/core/tracker_sample.hpp"
#include "ctrforce/estimator/estimator.hpp"
#include "ctrforce/estimator/plausibility.hpp"

namespace ctrforce {

/// An implausible measurement at one sample (PlausibilityCheck), and where it came from.
struct SampleWarning {
  long sample = 0;  ///< 1-based sample of the run
  long line = 0;    ///< 1-based line in the log (0: not from a file)
  std::string message;
};

/// Steps an Estimator (kept by reference: it must outlive the session) through samples.
class EstimatorSession {
 public:
  explicit EstimatorSession(Estimator& estimator, std::string source = "<samples>",
                            PlausibilityOptions plausibility = {})
      : estimator_(estimator), source_(std::move(source)), check_(plausibility) {}

  /// One sample; warnings() then holds this sample's plausibility warnings. An error is
  /// rethrown with where() in front, as the same type (InputError, ConvergenceError, ...).
  const Estimate& step(const TrackerSample& s);

  const Estimate& last() const { return last_; }
  const std::vector<SampleWarning>& warnings() const { return warnings_; }
  Estimator& estimator() { return estimator_; }
  const Estimator& estimator() const { return estimator_; }
  const std::string& source() const { return source_; }

  /// "source:line" for a sample from a file, else "source" (the estimator's errors name the sample).
  std::string where(const TrackerSample& s) const;

 private:
  Estimator& estimator_;
  std::string source_;
  PlausibilityCheck check_;
  Estimate last_;
  std::vector<SampleWarning> warnings_;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ESTIMATOR_SESSION)
CTRFORCE_INLINE std::string EstimatorSession::where(const TrackerSample& s) const {
  return s.line > 0 ? source_ + ":" + std::to_string(s.line) : source_;
}

CTRFORCE_INLINE const Estimate& EstimatorSession::step(const TrackerSample& s) {
  warnings_.clear();
  const std::string at = where(s);
  try {
    last_ = estimator_.update(s.t, s.q, s.positions, s.orientations);
  } catch (const InputError& e) {
    throw InputError(at + ": " + e.what());
  } catch (const ConvergenceError& e) {
    throw ConvergenceError(at + ": " + e.what(), e.residual(), e.iterations());
  } catch (const std::exception& e) {
    throw std::runtime_error(at + ": " + e.what());
  }
  for (std::string& w : check_.check(s.positions, last_.sensors, s.q.robot_length()))
    warnings_.push_back({last_.sample, s.line, std::move(w)});
  return last_;
}
#endif

}  // namespace ctrforce
