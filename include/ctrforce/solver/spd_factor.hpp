// ctrforce — a symmetric positive definite matrix by its Cholesky factor: solves, and the
// explicit inverse (as LAPACK's potri). The Kalman estimator factors and inverts its prior and
// its information matrix every sample; with many points (3 NF = 150 states) that is most of
// its time, so the factor keeps its storage between calls (no allocation, no page faults) and,
// in builds that define CTRFORCE_HAVE_LAPACK, hands matrices from kLapackSize rows on to
// LAPACK: dpotrf, and the inverse as potri computes it, from trmm and lauum. The build links
// OpenBLAS for them (CMakeLists.txt), whose kernels are chosen at run time for the CPU (AVX2,
// AVX-512): 2-3x the speed of Eigen compiled for the x86-64 baseline (SSE2), without giving up
// portable binaries. Below kLapackSize Eigen is faster (no call overhead); it is used in every
// build.
#pragma once

#include <algorithm>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#ifdef CTRFORCE_HAVE_LAPACK
#include <cstddef>
extern "C" {
// Fortran LAPACK (column-major, lower triangle with uplo = 'L'); the trailing length is the
// hidden length of the character argument.
void dpotrf_(const char* uplo, const int* n, double* a, const int* lda, int* info, std::size_t uplo_len);
void dtrti2_(const char* uplo, const char* diag, const int* n, double* a, const int* lda, int* info, std::size_t,
             std::size_t);
void dlauum_(const char* uplo, const int* n, double* a, const int* lda, int* info, std::size_t);
void dtrmm_(const char* side, const char* uplo, const char* transa, const char* diag, const int* m, const int* n,
            const double* alpha, const double* a, const int* lda, double* b, const int* ldb, std::size_t, std::size_t,
            std::size_t, std::size_t);
}
#endif

namespace ctrforce::solver {

/// True when this build hands large factorisations to LAPACK.
constexpr bool kHaveLapack =
#ifdef CTRFORCE_HAVE_LAPACK
    true;
#else
    false;
#endif

class SpdFactor {
 public:
  /// Rows from which LAPACK takes over: on this project's benchmark machine a factor and
  /// inverse take the same time both ways at about 20 rows; LAPACK is 2x faster at 45 rows and
  /// 3x at 150 than Eigen for SSE2.
  static constexpr Eigen::Index kLapackSize = 24;

  /// automatic: LAPACK from kLapackSize rows where the build has it; eigen: Eigen always (the
  /// tests compare the two).
  enum class Backend { automatic, eigen };

  explicit SpdFactor(Backend backend = Backend::automatic) : lapack_(backend == Backend::automatic) {}
  explicit SpdFactor(const Eigen::MatrixXd& A, Backend backend = Backend::automatic) : SpdFactor(backend) {
    compute(A);
  }

  /// Factors A = L L^T (A symmetric; its lower triangle is read). False when A is not
  /// numerically positive definite (then nothing else may be called until a compute succeeds).
  bool compute(const Eigen::MatrixXd& A) {
    L_ = A;
    return decompose();
  }

  /// As compute, taking A's storage (A is left with unspecified contents): no copy.
  bool compute_in_place(Eigen::MatrixXd& A) {
    L_.swap(A);
    return decompose();
  }

  bool ok() const { return ok_; }
  Eigen::Index rows() const { return L_.rows(); }
  /// L in the lower triangle (the strict upper triangle is unspecified).
  const Eigen::MatrixXd& factor() const { return L_; }

  /// A^-1 b.
  Eigen::VectorXd solve(const Eigen::VectorXd& b) const {
    Eigen::VectorXd x = b;
    const auto L = L_.triangularView<Eigen::Lower>();
    L.solveInPlace(x);
    L.adjoint().solveInPlace(x);
    return x;
  }

  /// A^-1 into `out` (resized; its storage is reused when it has the size), exactly symmetric.
  void inverse(Eigen::MatrixXd& out) const {
#ifdef CTRFORCE_HAVE_LAPACK
    if (uses_lapack()) {
      out = L_;
      lapack_inverse_in_place(out);
      return;
    }
#endif
    blocked_inverse(out);
  }

  /// As inverse, in the factor's own storage: the factor is used up (ok() is false after).
  void take_inverse(Eigen::MatrixXd& out) {
#ifdef CTRFORCE_HAVE_LAPACK
    if (uses_lapack()) {
      out.swap(L_);
      lapack_inverse_in_place(out);
      ok_ = false;
      return;
    }
#endif
    blocked_inverse(out);
    ok_ = false;
  }

  Eigen::MatrixXd inverse() const {
    Eigen::MatrixXd out;
    inverse(out);
    return out;
  }

 private:
  bool uses_lapack() const { return kHaveLapack && lapack_ && L_.rows() >= kLapackSize; }

  bool decompose() {
    const Eigen::Index n = L_.rows();
#ifdef CTRFORCE_HAVE_LAPACK
    if (uses_lapack()) {
      const int ni = static_cast<int>(n);
      int info = 0;
      dpotrf_("L", &ni, L_.data(), &ni, &info, 1);
      ok_ = info == 0;
      return ok_;
    }
#endif
    Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> llt(L_);  // in place: L in the lower triangle
    ok_ = n == 0 || llt.info() == Eigen::Success;
    return ok_;
  }

#ifdef CTRFORCE_HAVE_LAPACK
  /// The factor in `a` replaced by A^-1: potri = trtri + lauum; OpenBLAS's trtri does its diagonal blocks
  /// with level-2 kernels (three quarters of potri's time at 150 rows), lower_inverse with trmm.
  static void lapack_inverse_in_place(Eigen::MatrixXd& a) {
    const int n = static_cast<int>(a.rows());
    lower_inverse(a.data(), n, n);
    int info = 0;
    dlauum_("L", &n, a.data(), &n, &info, 1);  // X^T X of X = L^-1
    a.triangularView<Eigen::StrictlyUpper>() = a.transpose();
  }

  /// The lower triangle of the n x n block at `a` (leading dimension lda), L, replaced by L^-1:
  /// recursively, [L11 0; L21 L22]^-1 = [X11 0; -X22 L21 X11  X22] with X = L^-1 of the blocks.
  static void lower_inverse(double* a, int n, int lda) {
    constexpr int kLeaf = 16;
    int info = 0;
    if (n <= kLeaf) {
      dtrti2_("L", "N", &n, a, &lda, &info, 1, 1);
      return;
    }
    const int n1 = std::max(8, n / 16 * 8), n2 = n - n1;  // a multiple of the SIMD width
    double* a11 = a;
    double* a21 = a + n1;
    double* a22 = a + n1 + static_cast<std::ptrdiff_t>(n1) * lda;
    lower_inverse(a11, n1, lda);
    lower_inverse(a22, n2, lda);
    const double one = 1.0, minus_one = -1.0;
    dtrmm_("R", "L", "N", "N", &n2, &n1, &one, a11, &lda, a21, &lda, 1, 1, 1, 1);        // L21 X11
    dtrmm_("L", "L", "N", "N", &n2, &n1, &minus_one, a22, &lda, a21, &lda, 1, 1, 1, 1);  // -X22 L21 X11
  }
#endif

  /// As potri: first X = L^-1 (lower triangular), then X^T X, both by column blocks that skip
  /// the zero triangle; about 2 n^3 / 3 flops against 2 n^3 for a dense solve of the identity.
  void blocked_inverse(Eigen::MatrixXd& out) const {
    const Eigen::Index n = L_.rows();
    constexpr Eigen::Index kBlock = 32;
    // X = L^-1: the columns j..j+b of X are zero above row j, so only L(j:, j:) takes part.
    X_.setZero(n, n);
    for (Eigen::Index j = 0; j < n; j += kBlock) {
      const Eigen::Index b = std::min(kBlock, n - j);
      auto columns = X_.block(j, j, n - j, b);
      columns.topRows(b).setIdentity();
      L_.bottomRightCorner(n - j, n - j).triangularView<Eigen::Lower>().solveInPlace(columns);
    }
    // A^-1 = X^T X = sum over row blocks k of X(k, 0:k+b)^T X(k, 0:k+b): rows k..k+b of X are
    // zero right of column k+b, so each block updates the leading (k+b) square only.
    out.setZero(n, n);
    for (Eigen::Index k = 0; k < n; k += kBlock) {
      const Eigen::Index b = std::min(kBlock, n - k);
      const Eigen::Index m = k + b;
      out.topLeftCorner(m, m).selfadjointView<Eigen::Lower>().rankUpdate(X_.block(k, 0, b, m).transpose());
    }
    out.triangularView<Eigen::StrictlyUpper>() = out.transpose();
  }

  Eigen::MatrixXd L_;
  mutable Eigen::MatrixXd X_;  // workspace of blocked_inverse
  bool lapack_ = true;
  bool ok_ = false;
};

}  // namespace ctrforce::solver
