#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "eigen_kernels.hpp"

// The eigenvalues of a real matrix are those of Eigen's EigenSolver, bit for
// bit (tests/core/eigen_kernels_test.cpp), found with less work: Eigen's
// Hessenberg reduction, then Eigen's RealSchur iteration (the same shifts,
// deflation tests and Householder reflectors) with two changes.
// * The reflectors are applied by plain loops with the rounding of Eigen's
//   generic applyHouseholderOnTheLeft/Right, which for 3-element reflectors
//   cost more in their set-up than in their arithmetic.
// * Without Schur vectors, a reflector applied from the left updates the
//   columns up to the active window's last (iu) only. The columns to the
//   right couple the window to blocks already split off below it, which no
//   later step reads: iu only decreases. Applied from the right, a reflector
//   still updates every row above the window. Eigen does not zero the
//   subdiagonal entry that separates the window from the rows above, and a
//   later deflation test can find it no longer small and widen the window
//   upwards.
// With Schur vectors (the Schur form, the eigenvectors) every column is
// updated as in Eigen, and so are the vectors; the eigenvectors are then
// EigenSolver's back substitution, step for step. At n = 100 the
// eigenvalues take half the time of EigenSolver's (docs/performance.md).

namespace formation::core::detail {
namespace {

using Eigen::Index;

// H = I − τ v vᵀ with v = (1, e) of length N (3 in a Francis step, 2 at its
// end), applied to rows r … r+N−1 of columns c0 … c1 from the left, or to
// columns c … c+N−1 of rows r0 … r1 from the right.
template <std::size_t N>
using essential_part = Eigen::Matrix<double, static_cast<int>(N) - 1, 1>;

template <std::size_t N>
void reflect_rows(rmatrix& t, Index r, Index c0, Index c1, const essential_part<N>& e, double tau) {
  const essential_part<N> te = tau * e;
  for (Index j = c0; j <= c1; ++j) {
    double* x = &t(r, j);
    double sum = e(0) * x[1];
    for (Index k = 1; k + 1 < static_cast<Index>(N); ++k) sum += e(k) * x[k + 1];
    const double s = sum + x[0];
    x[0] = x[0] - tau * s;
    for (Index k = 0; k + 1 < static_cast<Index>(N); ++k) x[k + 1] = x[k + 1] - te(k) * s;
  }
}

template <std::size_t N>
void reflect_columns(rmatrix& t, Index r0, Index r1, Index c, const essential_part<N>& e,
                     double tau) {
  std::array<double*, N> col{};
  for (std::size_t k = 0; k < N; ++k) col[k] = &t(0, c + static_cast<Index>(k));
  for (Index i = r0; i <= r1; ++i) {
    double sum = col[1][i] * e(0);
    for (std::size_t k = 1; k + 1 < N; ++k) sum += col[k + 1][i] * e(static_cast<Index>(k));
    const double ts = tau * (sum + col[0][i]);
    col[0][i] = col[0][i] - ts;
    for (std::size_t k = 0; k + 1 < N; ++k) {
      col[k + 1][i] = col[k + 1][i] - ts * e(static_cast<Index>(k));
    }
  }
}

// RealSchur::computeFromHessenberg, step for step; t is the Hessenberg
// matrix on entry. Without u (eigenvalues only) t holds the quasi-triangular
// form's diagonal blocks on success; with u (Hessenberg's Q on entry) t is
// the whole quasi-triangular form and u its Schur vectors.
class schur_iteration {
 public:
  schur_iteration(rmatrix& t, rmatrix* u) : t_(t), u_(u), size_(t.cols()) {}

  bool run() {
    const Index max_iterations = 40 * size_;  // RealSchur's m_maxIterationsPerRow
    double norm = 0.0;
    for (Index j = 0; j < size_; ++j) {
      norm += t_.col(j).segment(0, std::min(size_, j + 2)).cwiseAbs().sum();
    }
    if (norm == 0.0) return true;
    const double eps = std::numeric_limits<double>::epsilon();
    const double zero = std::max(norm * eps * eps, std::numeric_limits<double>::min());
    Index iu = size_ - 1;
    Index iter = 0;
    Index total = 0;
    double exshift = 0.0;
    while (iu >= 0) {
      const Index il = small_subdiagonal(iu, zero);
      if (il == iu) {  // one root
        t_(iu, iu) = t_(iu, iu) + exshift;
        if (iu > 0) t_(iu, iu - 1) = 0.0;
        iu -= 1;
        iter = 0;
      } else if (il == iu - 1) {  // two roots
        split_two_rows(iu, exshift);
        iu -= 2;
        iter = 0;
      } else {
        Eigen::Vector3d shift;
        compute_shift(iu, iter, exshift, shift);
        ++iter;
        if (++total > max_iterations) return false;
        Eigen::Vector3d first = Eigen::Vector3d::Zero();
        const Index im = francis_start(il, iu, shift, first);
        francis_step(il, im, iu, first);
      }
    }
    return true;
  }

 private:
  Index small_subdiagonal(Index iu, double zero) const {
    Index res = iu;
    while (res > 0) {
      double s = std::abs(t_(res - 1, res - 1)) + std::abs(t_(res, res));
      s = std::max(s * std::numeric_limits<double>::epsilon(), zero);
      if (std::abs(t_(res, res - 1)) <= s) break;
      --res;
    }
    return res;
  }

  // Rows and columns iu−1, iu split off; a real pair is rotated to
  // triangular form. Without u only the 2 × 2 block is rotated: the rest of
  // its rows and columns couple it to blocks whose eigenvalues it does not
  // change.
  void split_two_rows(Index iu, double exshift) {
    const double p = 0.5 * (t_(iu - 1, iu - 1) - t_(iu, iu));
    const double q = p * p + t_(iu, iu - 1) * t_(iu - 1, iu);
    t_(iu, iu) += exshift;
    t_(iu - 1, iu - 1) += exshift;
    if (q >= 0.0) {
      const double z = std::sqrt(std::abs(q));
      Eigen::JacobiRotation<double> rot;
      rot.makeGivens(p >= 0.0 ? p + z : p - z, t_(iu, iu - 1));
      if (u_ != nullptr) {
        t_.rightCols(size_ - iu + 1).applyOnTheLeft(iu - 1, iu, rot.adjoint());
        t_.topRows(iu + 1).applyOnTheRight(iu - 1, iu, rot);
        u_->applyOnTheRight(iu - 1, iu, rot);
      } else {
        auto columns = t_.block(0, iu - 1, size_, 2);
        columns.applyOnTheLeft(iu - 1, iu, rot.adjoint());
        auto rows = t_.block(iu - 1, 0, 2, size_);
        rows.applyOnTheRight(iu - 1, iu, rot);
      }
      t_(iu, iu - 1) = 0.0;
    }
    if (iu > 1) t_(iu - 1, iu - 2) = 0.0;
  }

  void compute_shift(Index iu, Index iter, double& exshift, Eigen::Vector3d& info) {
    info(0) = t_(iu, iu);
    info(1) = t_(iu - 1, iu - 1);
    info(2) = t_(iu, iu - 1) * t_(iu - 1, iu);
    if (iter == 10) {  // Wilkinson's exceptional shift
      exshift += info(0);
      for (Index i = 0; i <= iu; ++i) t_(i, i) -= info(0);
      const double s = std::abs(t_(iu, iu - 1)) + std::abs(t_(iu - 1, iu - 2));
      info(0) = 0.75 * s;
      info(1) = 0.75 * s;
      info(2) = -0.4375 * s * s;
    }
    if (iter == 30) {  // MATLAB's ad hoc shift
      double s = (info(1) - info(0)) / 2.0;
      s = s * s + info(2);
      if (s > 0.0) {
        s = std::sqrt(s);
        if (info(1) < info(0)) s = -s;
        s = s + (info(1) - info(0)) / 2.0;
        s = info(0) - info(2) / s;
        exshift += s;
        for (Index i = 0; i <= iu; ++i) t_(i, i) -= s;
        info.setConstant(0.964);
      }
    }
  }

  // RealSchur::initFrancisQRStep: where the step starts, and its first
  // Householder vector.
  Index francis_start(Index il, Index iu, const Eigen::Vector3d& info, Eigen::Vector3d& v) const {
    Index im = iu - 2;
    for (; im >= il; --im) {
      const double tmm = t_(im, im);
      const double r = info(0) - tmm;
      const double s = info(1) - tmm;
      v(0) = (r * s - info(2)) / t_(im + 1, im) + t_(im, im + 1);
      v(1) = t_(im + 1, im + 1) - tmm - r - s;
      v(2) = t_(im + 2, im + 1);
      if (im == il) break;
      const double lhs = t_(im, im - 1) * (std::abs(v(1)) + std::abs(v(2)));
      const double rhs =
          v(0) * (std::abs(t_(im - 1, im - 1)) + std::abs(tmm) + std::abs(t_(im + 1, im + 1)));
      if (std::abs(lhs) < std::numeric_limits<double>::epsilon() * rhs) break;
    }
    return im;
  }

  // RealSchur::performFrancisQRStep on rows il … iu and columns im … iu.
  void francis_step(Index il, Index im, Index iu, const Eigen::Vector3d& first) {
    for (Index k = im; k <= iu - 2; ++k) {
      const Eigen::Vector3d v = k == im ? first : Eigen::Vector3d(t_.block<3, 1>(k, k - 1));
      double tau = 0.0;
      double beta = 0.0;
      Eigen::Vector2d ess;
      v.makeHouseholder(ess, tau, beta);
      if (beta == 0.0) continue;
      if (k == im && k > il) {
        t_(k, k - 1) = -t_(k, k - 1);
      } else if (k != im) {
        t_(k, k - 1) = beta;
      }
      reflect_rows<3>(t_, k, k, last_column(iu), ess, tau);
      reflect_columns<3>(t_, 0, std::min(iu, k + 3), k, ess, tau);
      if (u_ != nullptr) reflect_columns<3>(*u_, 0, size_ - 1, k, ess, tau);
    }
    const Eigen::Vector2d v = t_.block<2, 1>(iu - 1, iu - 2);
    double tau = 0.0;
    double beta = 0.0;
    Eigen::Matrix<double, 1, 1> ess;
    v.makeHouseholder(ess, tau, beta);
    if (beta != 0.0) {
      t_(iu - 1, iu - 2) = beta;
      reflect_rows<2>(t_, iu - 1, iu - 1, last_column(iu), ess, tau);
      reflect_columns<2>(t_, 0, iu, iu - 1, ess, tau);
      if (u_ != nullptr) reflect_columns<2>(*u_, 0, size_ - 1, iu - 1, ess, tau);
    }
    for (Index i = im + 2; i <= iu; ++i) {
      t_(i, i - 2) = 0.0;
      if (i > im + 2) t_(i, i - 3) = 0.0;
    }
  }

  // The last column a reflector from the left updates (see the top of the file).
  Index last_column(Index iu) const { return u_ != nullptr ? size_ - 1 : iu; }

  rmatrix& t_;
  rmatrix* u_;
  const Index size_;
};

// EigenSolver::compute's reading of the quasi-triangular form, whose
// entries are to be multiplied by `scale`.
cvector block_eigenvalues(const rmatrix& t, double scale) {
  const Index n = t.rows();
  cvector out(n);
  Index i = 0;
  while (i < n) {
    if (i == n - 1 || t(i + 1, i) * scale == 0.0) {
      out(i) = t(i, i) * scale;
      ++i;
      continue;
    }
    const double a = t(i, i) * scale;
    const double d = t(i + 1, i + 1) * scale;
    const double p = 0.5 * (a - d);
    double t0 = t(i + 1, i) * scale;
    double t1 = t(i, i + 1) * scale;
    const double largest = std::max(std::abs(p), std::max(std::abs(t0), std::abs(t1)));
    t0 /= largest;
    t1 /= largest;
    const double p0 = p / largest;
    const double z = largest * std::sqrt(std::abs(p0 * p0 + t0 * t1));
    out(i) = complex(d + p, z);
    out(i + 1) = complex(d + p, -z);
    i += 2;
  }
  return out;
}

// RealSchur::compute with U; false when its iteration did not converge.
bool real_schur(const rmatrix& m, rmatrix& t, rmatrix& u) {
  const Index n = m.rows();
  const double scale = n == 0 ? 0.0 : m.cwiseAbs().maxCoeff();
  if (scale < std::numeric_limits<double>::min()) {
    t = rmatrix::Zero(n, n);
    u = rmatrix::Identity(n, n);
    return true;
  }
  const Eigen::HessenbergDecomposition<rmatrix> hessenberg(m / scale);
  t = hessenberg.matrixH();
  u = hessenberg.matrixQ();
  if (!schur_iteration(t, &u).run()) return false;
  t *= scale;
  return true;
}

}  // namespace

cvector kernels<double>::eigenvalues(const matrix& m) {
  const Index n = m.rows();
  if (n == 0) return cvector(0);
  // RealSchur::compute: a matrix below the smallest normal number is zero;
  // the rest is scaled to entries of at most 1.
  const double scale = m.cwiseAbs().maxCoeff();
  if (scale < std::numeric_limits<double>::min()) return cvector::Zero(n);
  rmatrix t = Eigen::HessenbergDecomposition<rmatrix>(m / scale).matrixH();
  if (!schur_iteration(t, nullptr).run()) {
    return cvector::Constant(n, std::numeric_limits<double>::quiet_NaN());
  }
  return block_eigenvalues(t, scale);
}

void kernels<double>::eigen_decomposition(const matrix& m, cvector& values, cmatrix& x) {
  rmatrix t;
  rmatrix u;
  const bool converged = real_schur(m, t, u);
  if (converged) values = block_eigenvalues(t, 1.0);
  if (!converged || !values.allFinite()) {
    values = cvector::Constant(m.rows(), std::numeric_limits<double>::quiet_NaN());
    x = cmatrix::Constant(m.rows(), m.rows(), std::numeric_limits<double>::quiet_NaN());
    return;
  }
  x = eigenvectors_of_real_schur_form(std::move(t), std::move(u), values);
}

bool real_schur_form(const rmatrix& m, cmatrix& t, cmatrix& u) {
  const Eigen::Index n = m.rows();
  rmatrix real_t;
  rmatrix real_u;
  if (!real_schur(m, real_t, real_u)) {
    t = cmatrix::Constant(n, n, std::numeric_limits<double>::quiet_NaN());
    u = t;
    return false;
  }
  t = real_t.cast<complex>();
  u = real_u.cast<complex>();
  // A 2 × 2 block [a b; c d] (c ≠ 0) holds a conjugate pair. Its eigenvector
  // for λ = (a + d)/2 + √(((a − d)/2)² + bc) is v = (λ − d, c)/r; with
  // Q = [v, w], w = (−conj v₂, conj v₁), Qᴴ [a b; c d] Q is upper triangular.
  for (Index k = n - 1; k >= 1; --k) {
    const double c = real_t(k, k - 1);
    if (c == 0.0) continue;
    const double a = real_t(k - 1, k - 1);
    const double b = real_t(k - 1, k);
    const double d = real_t(k, k);
    const double half = 0.5 * (a - d);
    const complex shift = half + std::sqrt(complex(half * half + b * c));  // λ − d
    const double r = std::hypot(std::abs(shift), c);
    const complex v1 = shift / r;
    const double v2 = c / r;
    for (Index j = k - 1; j < n; ++j) {  // rows k − 1, k from the left by Qᴴ
      const complex x = t(k - 1, j);
      const complex y = t(k, j);
      t(k - 1, j) = std::conj(v1) * x + v2 * y;
      t(k, j) = -v2 * x + v1 * y;
    }
    // Columns k − 1, k of rows 0 … last − 1 from the right by Q.
    const auto rotate_columns = [&](cmatrix& z, Index last) {
      for (Index i = 0; i < last; ++i) {
        const complex x = z(i, k - 1);
        const complex y = z(i, k);
        z(i, k - 1) = x * v1 + y * v2;
        z(i, k) = -x * v2 + y * std::conj(v1);
      }
    };
    rotate_columns(t, k + 1);
    rotate_columns(u, n);
    t(k, k - 1) = 0.0;
    --k;  // blocks do not overlap
  }
  return true;
}

}  // namespace formation::core::detail
