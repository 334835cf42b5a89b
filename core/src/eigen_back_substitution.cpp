#include <algorithm>
#include <cmath>
#include <limits>

#include "eigen_kernels.hpp"

// EigenSolver's eigenvectors from the real Schur form, bit for bit
// (tests/core/eigen_kernels_test.cpp): its back substitution on the
// quasi-triangular form, the back transformation by the Schur vectors and
// the normalisation of EigenSolver::eigenvectors, step by step.

namespace formation::core::detail {
namespace {

using Eigen::Index;

// EigenSolver's back substitution, step for step: the eigenvectors of the
// quasi-triangular t, in the columns of t, for the real eigenvalue p at
// column n (real_vector) or the pair p ± iq in columns n − 1, n
// (complex_vectors). `values` are t's eigenvalues, as block_eigenvalues
// reads them.
class back_substitution {
 public:
  back_substitution(rmatrix& t, const cvector& values) : t_(t), values_(values) {
    for (Index j = 0; j < t.rows(); ++j) {
      const Index from = std::max<Index>(j - 1, 0);
      norm_ += t_.row(j).segment(from, t.rows() - from).cwiseAbs().sum();
    }
  }
  [[nodiscard]] bool trivial() const { return norm_ == 0.0; }

  void real_vector(Index n) {
    const double p = values_(n).real();
    double lastr = 0.0;
    double lastw = 0.0;
    Index l = n;
    t_(n, n) = 1.0;
    for (Index i = n - 1; i >= 0; i--) {
      const double w = t_(i, i) - p;
      const double r = t_.row(i).segment(l, n - l + 1).dot(t_.col(n).segment(l, n - l + 1));
      if (values_(i).imag() < 0.0) {
        lastw = w;
        lastr = r;
        continue;
      }
      l = i;
      if (values_(i).imag() == 0.0) {
        t_(i, n) = w != 0.0 ? -r / w : -r / (eps * norm_);
      } else {
        const double x = t_(i, i + 1);
        const double y = t_(i + 1, i);
        const double re = values_(i).real() - p;
        const double denom = re * re + values_(i).imag() * values_(i).imag();
        const double t = (x * lastr - lastw * r) / denom;
        t_(i, n) = t;
        t_(i + 1, n) = std::abs(x) > std::abs(lastw) ? (-r - w * t) / x : (-lastr - y * t) / lastw;
      }
      const double t = std::abs(t_(i, n));  // overflow control
      if ((eps * t) * t > 1.0) t_.col(n).tail(t_.rows() - i) /= t;
    }
  }

  void complex_vectors(Index n) {
    const double p = values_(n).real();
    const double q = values_(n).imag();
    // The last component is imaginary, so the system is triangular.
    if (std::abs(t_(n, n - 1)) > std::abs(t_(n - 1, n))) {
      t_(n - 1, n - 1) = q / t_(n, n - 1);
      t_(n - 1, n) = -(t_(n, n) - p) / t_(n, n - 1);
    } else {
      const complex cc = complex(0.0, -t_(n - 1, n)) / complex(t_(n - 1, n - 1) - p, q);
      t_(n - 1, n - 1) = cc.real();
      t_(n - 1, n) = cc.imag();
    }
    t_(n, n - 1) = 0.0;
    t_(n, n) = 1.0;
    double lastra = 0.0;
    double lastsa = 0.0;
    double lastw = 0.0;
    Index l = n - 1;
    for (Index i = n - 2; i >= 0; i--) {
      const double ra = t_.row(i).segment(l, n - l + 1).dot(t_.col(n - 1).segment(l, n - l + 1));
      const double sa = t_.row(i).segment(l, n - l + 1).dot(t_.col(n).segment(l, n - l + 1));
      const double w = t_(i, i) - p;
      if (values_(i).imag() < 0.0) {
        lastw = w;
        lastra = ra;
        lastsa = sa;
        continue;
      }
      l = i;
      if (values_(i).imag() == 0.0) {
        const complex cc = complex(-ra, -sa) / complex(w, q);
        t_(i, n - 1) = cc.real();
        t_(i, n) = cc.imag();
      } else {
        pair_rows(i, n, {ra, sa, w}, {lastra, lastsa, lastw});
      }
      const double t = std::max(std::abs(t_(i, n - 1)), std::abs(t_(i, n)));  // overflow control
      if ((eps * t) * t > 1.0) t_.block(i, n - 1, t_.rows() - i, 2) /= t;
    }
  }

 private:
  static constexpr double eps = std::numeric_limits<double>::epsilon();
  struct sums {
    double ra, sa, w;
  };

  // Rows i, i + 1 (a conjugate pair of t) of the complex vector at columns n − 1, n.
  void pair_rows(Index i, Index n, sums now, sums last) {
    const double p = values_(n).real();
    const double q = values_(n).imag();
    const double x = t_(i, i + 1);
    const double y = t_(i + 1, i);
    const double re = values_(i).real() - p;
    double vr = re * re + values_(i).imag() * values_(i).imag() - q * q;
    const double vi = re * 2.0 * q;
    if (vr == 0.0 && vi == 0.0) {
      vr = eps * norm_ *
           (std::abs(now.w) + std::abs(q) + std::abs(x) + std::abs(y) + std::abs(last.w));
    }
    complex cc = complex(x * last.ra - last.w * now.ra + q * now.sa,
                         x * last.sa - last.w * now.sa - q * now.ra) /
                 complex(vr, vi);
    t_(i, n - 1) = cc.real();
    t_(i, n) = cc.imag();
    if (std::abs(x) > std::abs(last.w) + std::abs(q)) {
      t_(i + 1, n - 1) = (-now.ra - now.w * t_(i, n - 1) + q * t_(i, n)) / x;
      t_(i + 1, n) = (-now.sa - now.w * t_(i, n) - q * t_(i, n - 1)) / x;
    } else {
      cc = complex(-last.ra - y * t_(i, n - 1), -last.sa - y * t_(i, n)) / complex(last.w, q);
      t_(i + 1, n - 1) = cc.real();
      t_(i + 1, n) = cc.imag();
    }
  }

  rmatrix& t_;
  const cvector& values_;
  double norm_ = 0.0;
};

// EigenSolver::eigenvectors: the real columns v of the back-transformed
// vectors as unit complex columns, a pair's (a, b) as a ± ib.
cmatrix unit_eigenvectors(const rmatrix& v, const cvector& values) {
  const Index n = v.cols();
  const double precision = 2.0 * std::numeric_limits<double>::epsilon();
  cmatrix out(n, n);
  for (Index j = 0; j < n; ++j) {
    if (std::abs(values(j).imag()) <= std::abs(values(j).real()) * precision || j + 1 == n) {
      out.col(j) = v.col(j).cast<complex>();
      out.col(j).normalize();
      continue;
    }
    for (Index i = 0; i < n; ++i) {
      out(i, j) = complex(v(i, j), v(i, j + 1));
      out(i, j + 1) = complex(v(i, j), -v(i, j + 1));
    }
    out.col(j).normalize();
    out.col(j + 1).normalize();
    ++j;
  }
  return out;
}

}  // namespace

cmatrix eigenvectors_of_real_schur_form(rmatrix t, rmatrix u, const cvector& values) {
  back_substitution solve(t, values);
  if (!solve.trivial()) {
    for (Index n = t.rows() - 1; n >= 0; n--) {
      if (values(n).imag() == 0.0) {
        solve.real_vector(n);
      } else if (values(n).imag() < 0.0 && n > 0) {
        solve.complex_vectors(n);
        n--;
      }
    }
    for (Index j = t.rows() - 1; j >= 0; j--) {  // back to m's coordinates
      const rvector column = u.leftCols(j + 1) * t.col(j).segment(0, j + 1);
      u.col(j) = column;
    }
  }
  return unit_eigenvectors(u, values);
}

}  // namespace formation::core::detail
