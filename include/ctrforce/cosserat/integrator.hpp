// ctrforce — SUNDIALS integrators for the rod equations: restart at a section boundary,
// then advance (or interpolate) to output points inside the section.
#pragma once

#include <algorithm>
#include <memory>
#include <stdexcept>
#include <string>

#include <Eigen/Core>

#include <arkode/arkode_erkstep.h>
#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include "ctrforce/core/config.hpp"
#include "ctrforce/cosserat/nvector.hpp"
#include "ctrforce/cosserat/rod.hpp"
#include "ctrforce/cosserat/types.hpp"

namespace ctrforce::detail {

/// One ODE integrator over a fixed state size: restart at a section boundary, then advance
/// (or interpolate) to output points inside the section.
class OdeIntegrator {
 public:
  virtual ~OdeIntegrator() = default;
  OdeIntegrator(const OdeIntegrator&) = delete;  // owns SUNDIALS memory
  OdeIntegrator& operator=(const OdeIntegrator&) = delete;
  double* state() { return N_VGetArrayPointer(y_); }
  int size() const { return size_; }
  /// Restart at s0 from the current state, integrating no further than s_stop. `record`:
  /// outputs will be interpolated inside the section (the step is capped at max_step).
  virtual bool restart(double s0, double s_stop, bool record) = 0;
  /// Advance (or interpolate) to s_out; false on integrator failure.
  virtual bool advance(double s_out) = 0;
  /// Call at s = 0 of every integration.
  virtual void begin() {}

 protected:
  OdeIntegrator(int size, const CosseratOptions& opt, const Eigen::VectorXd& abstol);
  void release();
  static void check(int flag, const char* what) {
    if (flag != 0) throw std::runtime_error(std::string("SUNDIALS setup failed in ") + what);
  }
  int size_ = 0;
  double max_step_ = 0.0;  // step cap while recording (CosseratOptions::max_step)
  SUNContext ctx_ = nullptr;
  N_Vector y_ = nullptr;
  N_Vector atol_ = nullptr;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_COSSERAT_INTEGRATOR)
CTRFORCE_INLINE OdeIntegrator::OdeIntegrator(int size, const CosseratOptions& opt, const Eigen::VectorXd& abstol)
    : size_(size), max_step_(opt.max_step) {
  if (SUNContext_Create(nullptr, &ctx_) != 0) throw std::runtime_error("SUNContext_Create failed");
  y_ = nvec::make(size, ctx_);
  atol_ = nvec::make(size, ctx_);
  if (!y_ || !atol_) throw std::runtime_error("N_Vector allocation failed");
  N_VConst(0.0, y_);
  for (int i = 0; i < size; ++i) NV_Ith_S(atol_, i) = abstol(i % abstol.size());
}

CTRFORCE_INLINE void OdeIntegrator::release() {
  if (y_) N_VDestroy(y_);
  if (atol_) N_VDestroy(atol_);
  if (ctx_) SUNContext_Free(&ctx_);
  y_ = atol_ = nullptr;
}
#endif  // CTRFORCE_DEFINE_COSSERAT_INTEGRATOR

/// ARKODE explicit Runge-Kutta (Dormand-Prince 5(4), FSAL). Restarting it at a transition point
/// costs nothing beyond the step it takes: the previous section's step size is the first guess.
class ErkIntegrator final : public OdeIntegrator {
 public:
  ErkIntegrator(int size, RhsData* data, const CosseratOptions& opt, const Eigen::VectorXd& abstol);
  ~ErkIntegrator() override {
    if (mem_) ERKStepFree(&mem_);
    release();
  }
  bool restart(double s0, double s_stop, bool record) override;
  void begin() override { section_ = 0; }
  bool advance(double s_out) override {
    sunrealtype t = 0;
    return ERKStepEvolve(mem_, s_out, y_, &t, ARK_NORMAL) >= 0;
  }

 private:
  void* mem_ = nullptr;
  int section_ = 0;
  double first_step_ = 0.0;  // 0: let ARKODE estimate
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_COSSERAT_INTEGRATOR)
CTRFORCE_INLINE ErkIntegrator::ErkIntegrator(int size, RhsData* data, const CosseratOptions& opt,
                                             const Eigen::VectorXd& abstol)
    : OdeIntegrator(size, opt, abstol) {
  mem_ = ERKStepCreate(sundials_rhs, 0.0, y_, ctx_);
  if (!mem_) throw std::runtime_error("ARKODE allocation failed");
  check(ERKStepSVtolerances(mem_, opt.relative_tolerance, atol_), "ERKStepSVtolerances");
  check(ERKStepSetTableNum(mem_, ARKODE_DORMAND_PRINCE_7_4_5), "ERKStepSetTableNum");
  // Cubic Hermite from the step's end values and slopes: exact FSAL data, no extra RHS calls.
  check(ERKStepSetInterpolantDegree(mem_, 3), "ERKStepSetInterpolantDegree");
  check(ERKStepSetUserData(mem_, data), "ERKStepSetUserData");
  check(ERKStepSetMaxNumSteps(mem_, opt.max_ode_steps), "ERKStepSetMaxNumSteps");
  check(ERKStepSetErrHandlerFn(mem_, sundials_silent, nullptr), "ERKStepSetErrHandlerFn");
}

CTRFORCE_INLINE bool ErkIntegrator::restart(double s0, double s_stop, bool record) {
  // The step the controller would take next carries over to the next section; the first
  // section starts from what the previous integration's first section ended with.
  double h = 0.0;
  if (section_ > 0 && ERKStepGetCurrentStep(mem_, &h) != ARK_SUCCESS) h = 0.0;
  if (section_ == 1) first_step_ = h;
  if (section_ == 0) h = first_step_;
  ++section_;
  if (ERKStepReset(mem_, s0, y_) != ARK_SUCCESS) return false;
  const double cap = record ? max_step_ : 0.0;  // 0: no limit
  double h0 = std::min(h, s_stop - s0);
  if (cap > 0.0) h0 = std::min(h0, cap);
  return ERKStepSetMaxStep(mem_, cap) == ARK_SUCCESS && ERKStepSetInitStep(mem_, h0) == ARK_SUCCESS &&
         ERKStepSetStopTime(mem_, s_stop) == ARK_SUCCESS;
}
#endif  // CTRFORCE_DEFINE_COSSERAT_INTEGRATOR

/// CVODE Adams-Moulton + fixed-point iteration (the rod ODE is not stiff).
class AdamsIntegrator final : public OdeIntegrator {
 public:
  AdamsIntegrator(int size, RhsData* data, const CosseratOptions& opt, const Eigen::VectorXd& abstol);
  ~AdamsIntegrator() override;
  bool restart(double s0, double s_stop, bool record) override {
    return CVodeReInit(mem_, s0, y_) == CV_SUCCESS && CVodeSetMaxStep(mem_, record ? max_step_ : 0.0) == CV_SUCCESS &&
           CVodeSetStopTime(mem_, s_stop) == CV_SUCCESS;
  }
  bool advance(double s_out) override {
    sunrealtype t = 0;
    return CVode(mem_, s_out, y_, &t, CV_NORMAL) >= 0;
  }

 private:
  void* mem_ = nullptr;
  SUNNonlinearSolver nls_ = nullptr;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_COSSERAT_INTEGRATOR)
CTRFORCE_INLINE AdamsIntegrator::AdamsIntegrator(int size, RhsData* data, const CosseratOptions& opt,
                                                 const Eigen::VectorXd& abstol)
    : OdeIntegrator(size, opt, abstol) {
  mem_ = CVodeCreate(CV_ADAMS, ctx_);
  if (!mem_) throw std::runtime_error("CVODE allocation failed");
  check(CVodeInit(mem_, sundials_rhs, 0.0, y_), "CVodeInit");
  check(CVodeSVtolerances(mem_, opt.relative_tolerance, atol_), "CVodeSVtolerances");
  nls_ = SUNNonlinSol_FixedPoint(y_, 0, ctx_);
  check(CVodeSetNonlinearSolver(mem_, nls_), "CVodeSetNonlinearSolver");
  check(CVodeSetUserData(mem_, data), "CVodeSetUserData");
  check(CVodeSetMaxNumSteps(mem_, opt.max_ode_steps), "CVodeSetMaxNumSteps");
  check(CVodeSetErrHandlerFn(mem_, sundials_silent, nullptr), "CVodeSetErrHandlerFn");
}

CTRFORCE_INLINE AdamsIntegrator::~AdamsIntegrator() {
  if (mem_) CVodeFree(&mem_);
  if (nls_) SUNNonlinSolFree(nls_);
  release();
}
#endif  // CTRFORCE_DEFINE_COSSERAT_INTEGRATOR

CTRFORCE_INLINE std::unique_ptr<OdeIntegrator> make_integrator(int size, RhsData* data, const CosseratOptions& opt,
                                                               const Eigen::VectorXd& abstol);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_COSSERAT_INTEGRATOR)
CTRFORCE_INLINE std::unique_ptr<OdeIntegrator> make_integrator(int size, RhsData* data, const CosseratOptions& opt,
                                                               const Eigen::VectorXd& abstol) {
  if (opt.integrator == CosseratIntegrator::Adams) return std::make_unique<AdamsIntegrator>(size, data, opt, abstol);
  return std::make_unique<ErkIntegrator>(size, data, opt, abstol);
}
#endif

}  // namespace ctrforce::detail
