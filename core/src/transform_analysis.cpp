#include "formation/core/transform_analysis.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "formation/core/pairing.hpp"
#include "formation/core/spectrum.hpp"

namespace formation::core {

double zero_pivot_tolerance(double scale, int n) {
  return 64.0 * n * std::numeric_limits<double>::epsilon() * scale;
}

namespace {

// Leading minors det A_k from Gaussian elimination without pivoting, whose
// k-th pivot is exactly det A_k / det A_{k−1}. Where a pivot vanishes the
// elimination cannot go on; the remaining minors then come from an LU
// factorisation of each leading block (O(n⁴), only on that rare path).
void leading_minors(const cmatrix& a, const interrupt& stop, transform_analysis& out) {
  const Eigen::Index n = a.rows();
  const double tol = zero_pivot_tolerance(a.cwiseAbs().maxCoeff(), static_cast<int>(n));
  out.leading_minors = cvector::Zero(n);
  out.pivots.assign(static_cast<std::size_t>(n), std::nullopt);
  out.minor_vanishes.assign(static_cast<std::size_t>(n), false);

  cmatrix work = a;
  complex det = 1.0;
  Eigen::Index k = 0;
  for (; k < n; ++k) {
    stop.check_every(k, 16, "the leading minors");
    const complex pivot = work(k, k);
    if (std::abs(pivot) <= tol) break;
    det *= pivot;
    out.leading_minors(k) = det;
    out.pivots[static_cast<std::size_t>(k)] = pivot;
    if (k + 1 < n) {
      const Eigen::Index rest = n - k - 1;
      work.bottomRightCorner(rest, rest).noalias() -=
          work.col(k).tail(rest) * (work.row(k).tail(rest) / pivot);
    }
  }
  for (; k < n; ++k) {
    stop.check("the leading minors (a vanishing pivot: one LU per leading block)");
    const Eigen::Index size = k + 1;
    const complex minor = a.topLeftCorner(size, size).fullPivLu().determinant();
    out.leading_minors(k) = minor;
    // det A_k vanishes when its last pivot does: compare |det A_k / det A_{k−1}|
    // (or |det A_k| when there is no previous nonzero minor) with the tolerance.
    const bool previous_vanishes = k > 0 && out.minor_vanishes[static_cast<std::size_t>(k - 1)];
    const complex previous = k > 0 ? out.leading_minors(k - 1) : complex(1.0);
    if (!previous_vanishes) {
      const complex pivot = minor / previous;
      out.pivots[static_cast<std::size_t>(k)] = pivot;
      out.minor_vanishes[static_cast<std::size_t>(k)] = std::abs(pivot) <= tol;
    } else {
      const double scale = std::pow(a.cwiseAbs().maxCoeff(), static_cast<double>(size));
      out.minor_vanishes[static_cast<std::size_t>(k)] = std::abs(minor) <= tol * scale;
    }
    if (out.minor_vanishes[static_cast<std::size_t>(k)]) out.leading_minors(k) = 0.0;
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!out.minor_vanishes[static_cast<std::size_t>(i)]) continue;
    out.leading_minors_vanish = true;
    // pivots after a vanishing minor are undefined (division by zero)
    if (i + 1 < n) out.pivots[static_cast<std::size_t>(i + 1)] = std::nullopt;
  }
  // A pivot of exactly the vanishing minor is zero, keep it so: s_k = 0.
  for (std::size_t i = 0; i < out.minor_vanishes.size(); ++i) {
    if (out.minor_vanishes[i] && out.pivots[i]) out.pivots[i] = complex(0.0);
  }
}

void record_nested_ordering(const cmatrix& a, const interrupt& stop, transform_analysis& out) {
  std::optional<nested_elimination> e = nested_ordering(a, stop);
  if (!e) {
    out.nested_pivots = cvector::Zero(a.rows());
    return;
  }
  out.nested_ordering = std::move(e->ordering);
  out.nested_pivots = std::move(e->pivots);
}

}  // namespace

// Symmetric diagonal pivoting: at every step take the remaining index whose
// Schur-complement diagonal (the next pivot) is largest in modulus, unless
// the natural next index has a nonzero pivot.
std::optional<nested_elimination> nested_ordering(const cmatrix& a, const interrupt& stop) {
  require_square(a, "inverse");
  const Eigen::Index n = a.rows();
  const double tol = zero_pivot_tolerance(a.cwiseAbs().maxCoeff(), static_cast<int>(n));
  nested_elimination out{std::vector<int>(static_cast<std::size_t>(n)), cvector::Zero(n)};
  std::iota(out.ordering.begin(), out.ordering.end(), 0);
  cmatrix work = a;
  for (Eigen::Index k = 0; k < n; ++k) {
    stop.check_every(k, 16, "the nested ordering");
    const Eigen::Index rest = n - k;
    Eigen::Index best = 0;
    const double largest = work.diagonal().tail(rest).cwiseAbs().maxCoeff(&best);
    best += k;
    if (largest <= tol) return std::nullopt;  // every candidate pivot vanishes
    if (std::abs(work(k, k)) > tol) best = k;
    if (best != k) {
      work.row(k).swap(work.row(best));
      work.col(k).swap(work.col(best));
      std::swap(out.ordering[static_cast<std::size_t>(k)],
                out.ordering[static_cast<std::size_t>(best)]);
    }
    const complex pivot = work(k, k);
    out.pivots(k) = pivot;
    if (rest > 1) {
      work.bottomRightCorner(rest - 1, rest - 1).noalias() -=
          work.col(k).tail(rest - 1) * (work.row(k).tail(rest - 1) / pivot);
    }
  }
  return out;
}

int nonzero_leading_pivots(const cmatrix& a, const interrupt& stop) {
  require_square(a, "inverse");
  const Eigen::Index n = a.rows();
  const double tol = zero_pivot_tolerance(a.cwiseAbs().maxCoeff(), static_cast<int>(n));
  cmatrix work = a;
  for (Eigen::Index k = 0; k < n; ++k) {
    stop.check_every(k, 16, "the leading pivots");
    const complex pivot = work(k, k);
    if (!(std::abs(pivot) > tol)) return static_cast<int>(k);
    const Eigen::Index rest = n - k - 1;
    if (rest > 0) {
      work.bottomRightCorner(rest, rest).noalias() -=
          work.col(k).tail(rest) * (work.row(k).tail(rest) / pivot);
    }
  }
  return static_cast<int>(n);
}

namespace {

pairing_diagonal diagonal_of(const cmatrix& a, const std::vector<int>& sigma) {
  constexpr double infinity = std::numeric_limits<double>::infinity();
  const double largest = a.cwiseAbs().maxCoeff();
  pairing_diagonal out;
  out.smallest_relative = infinity;
  for (std::size_t k = 0; k < sigma.size(); ++k) {
    const double entry = std::abs(a(sigma[k], static_cast<Eigen::Index>(k)));
    out.log_product += entry > 0.0 ? std::log(entry) : -infinity;
    out.smallest_relative = std::min(out.smallest_relative, largest > 0.0 ? entry / largest : 0.0);
  }
  return out;
}

// The matched pairing and its diagonal beside the given one's.
void pairing_gain(const cmatrix& inverse, const interrupt& stop, transform_analysis& out) {
  out.given_diagonal = diagonal_of(inverse, identity_pairing(static_cast<int>(inverse.rows())));
  const pairing_matches matches = matched_pairing(inverse, 1, stop);
  if (!matches.found()) {
    out.matched_diagonal = {-std::numeric_limits<double>::infinity(), 0.0};
    return;
  }
  out.matched_pairing = matches.optima.front();
  out.matched_diagonal = diagonal_of(inverse, out.matched_pairing);
}

}  // namespace

transform_analysis analyze_inverse(const cmatrix& inverse, const interrupt& stop) {
  require_square(inverse, "inverse");
  require_finite(inverse, "inverse");
  transform_analysis out;
  out.inverse = inverse;
  leading_minors(inverse, stop, out);
  record_nested_ordering(inverse, stop, out);
  pairing_gain(inverse, stop, out);
  stop.check("the spectrum of inverse(Phi)");
  out.inverse_eigenvalues = eigenvalues(inverse);
  stop.check("the condition number");
  out.condition_number = condition_number(inverse);
  return out;
}

transform_analysis analyze(const transform& t, const interrupt& stop) {
  transform_analysis out = analyze_inverse(t.inverse(), stop);
  out.condition_number = t.condition_number();
  return out;
}

}  // namespace formation::core
