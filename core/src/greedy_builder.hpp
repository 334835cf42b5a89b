#pragma once
// Internal: the constructive step of MATH.md §3 with a greedy ordering,
// backtracking and first-order screening. Instantiated for real and complex
// scalars in greedy_builder_{real,complex}.cpp (they compile in parallel).
#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <numeric>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "eigen_kernels.hpp"
#include "formation/core/interrupt.hpp"
#include "formation/core/spectrum.hpp"
#include "formation/core/transform_analysis.hpp"

namespace formation::core::detail {

// One candidate extension of the ordering: the remaining index at `position`
// with d = t / s, where s is its Schur pivot; `margin` is ρ of the extended block.
struct extension {
  double margin = -std::numeric_limits<double>::infinity();
  Eigen::Index position = -1;
  double t = 0.0;
};

// The constructive step of MATH.md §3, with a greedy choice of the next index.
// State: the chosen indices S (in order) with D_S A_SS stable, and the Schur
// complement of A_SS over the remaining indices, whose diagonal holds every
// candidate pivot s_j = a_jj − A_jS A_SS⁻¹ A_Sj.
template <class Scalar>
class greedy_builder {
  using k = kernels<Scalar>;
  using matrix = typename k::matrix;
  using vector = typename k::vector;

 public:
  greedy_builder(const cmatrix& inverse, int screened, const interrupt& stop)
      : a_(k::from(inverse)),
        screened_(std::max(1, screened)),
        stop_(stop),
        tol_(zero_pivot_tolerance(a_.cwiseAbs().maxCoeff(), static_cast<int>(a_.rows()))) {
    state_.remaining.resize(static_cast<std::size_t>(a_.rows()));
    std::iota(state_.remaining.begin(), state_.remaining.end(), 0);
    state_.schur = a_;
  }

  // Runs the construction from the index `first`; false (with reason) if stuck.
  // A step whose margin collapses (falls under a fifth of the previous one)
  // usually means an earlier choice left a hard index behind: the builder
  // then steps back, bans that choice and tries the next best, within a
  // budget of min(n, 32) backtracks over the last few steps: past a few,
  // further backtracks at the last steps of a large n each cost a round of
  // O(n³) trials and rarely find a better step.
  bool run(int first, std::string& reason) {
    const auto pos = static_cast<Eigen::Index>(
        std::find(state_.remaining.begin(), state_.remaining.end(), first) -
        state_.remaining.begin());
    // The first pivot is an entry of A as stored, not the result of an
    // elimination: any nonzero value is exact, however small.
    const Scalar s = state_.schur(pos, pos);
    if (s == Scalar(0.0)) {
      reason = "diagonal entry " + std::to_string(first) + " vanishes";
      return false;
    }
    // λ₁ = d₁ a_ff = 1: the scale is irrelevant to ρ and fixed later.
    append(pos, Scalar(1.0) / s, 1.0);
    std::deque<builder_state> history;
    int backtracks_left = std::min(static_cast<int>(a_.rows()), max_backtracks);
    while (!state_.remaining.empty()) {
      stop_.check("the stabilizer search");
      const extension best = best_extension();
      const bool stuck = best.position < 0 || !(best.margin > 0.0);
      const bool collapsed = best.margin < collapse_ratio * state_.margin;
      if ((stuck || collapsed) && !history.empty() && backtracks_left > 0) {
        const int undone = history.back().chosen.size() < state_.chosen.size()
                               ? state_.chosen[history.back().chosen.size()]
                               : -1;
        state_ = std::move(history.back());
        history.pop_back();
        state_.banned.push_back(undone);
        --backtracks_left;
        continue;
      }
      if (stuck) {
        std::ostringstream msg;
        msg << "no remaining index extends the stable " << state_.chosen.size() << "x"
            << state_.chosen.size() << " block (every Schur pivot vanishes or no step size"
            << " keeps the spectrum in the right half plane)";
        reason = msg.str();
        return false;
      }
      history.push_back(state_);
      if (history.size() > max_history) history.pop_front();
      append(best.position, Scalar(best.t) / state_.schur(best.position, best.position),
             best.margin);
    }
    return true;
  }

  [[nodiscard]] cvector diagonal() const {
    cvector d = cvector::Zero(a_.rows());
    for (std::size_t i = 0; i < state_.chosen.size(); ++i) {
      d(state_.chosen[i]) = state_.d[static_cast<Eigen::Index>(i)];
    }
    return d;
  }
  [[nodiscard]] const std::vector<int>& ordering() const { return state_.chosen; }

 private:
  static constexpr double collapse_ratio = 0.2;
  static constexpr std::size_t max_history = 8;
  static constexpr int max_backtracks = 32;

  struct builder_state {
    std::vector<int> chosen;     // S, in order
    std::vector<int> remaining;  // the other indices, in the order of schur's rows
    std::vector<int> banned;     // indices not to be chosen next (after a backtrack)
    vector d;                    // d over S, in the order of `chosen`
    matrix schur;                // Schur complement of A_SS over `remaining`
    double margin = 1.0;         // ρ of D_S A_SS
  };

  void append(Eigen::Index position, Scalar d, double margin) {
    builder_state& st = state_;
    st.chosen.push_back(st.remaining[static_cast<std::size_t>(position)]);
    st.d.conservativeResize(st.d.size() + 1);
    st.d(st.d.size() - 1) = d;
    st.margin = margin;
    st.banned.clear();
    // Eliminate `position` from the Schur complement, then drop its row and column.
    const Scalar pivot = st.schur(position, position);
    const Eigen::Index r = st.schur.rows();
    const matrix updated = st.schur - st.schur.col(position) * (st.schur.row(position) / pivot);
    std::vector<Eigen::Index> keep;
    keep.reserve(static_cast<std::size_t>(r - 1));
    for (Eigen::Index i = 0; i < r; ++i) {
      if (i != position) keep.push_back(i);
    }
    st.schur = updated(keep, keep);
    st.remaining.erase(st.remaining.begin() + position);
  }

  // ρ of diag(d_S, t/s) A over S ∪ {j}.
  double trial_margin(const matrix& block, Scalar s, double t) const {
    stop_.check("the stabilizer search");
    const Eigen::Index m = block.rows();
    vector dd(m);
    dd.head(m - 1) = state_.d;
    dd(m - 1) = Scalar(t) / s;
    return margin(k::eigenvalues(matrix(dd.asDiagonal() * block)));
  }

  // The block A over S ∪ {j} for the candidate at `position`.
  matrix extended_block(Eigen::Index position) const {
    std::vector<int> indices = state_.chosen;
    indices.push_back(state_.remaining[static_cast<std::size_t>(position)]);
    return a_(indices, indices);
  }

  // True margin at the predicted τ; where that is not positive, smaller t
  // (the new eigenvalue ≈ t and the old ones move by O(t): small enough
  // always works, MATH.md §3).
  extension probe(extension e, double scale) const {
    const matrix block = extended_block(e.position);
    const Scalar s = state_.schur(e.position, e.position);
    e.margin = trial_margin(block, s, e.t);
    for (int shrink = 0; shrink < 12 && !(e.margin > 0.0) && e.t > 1e-15 * scale; ++shrink) {
      e.t /= 30.0;
      e.margin = trial_margin(block, s, e.t);
    }
    return e;
  }

  // Local refinement of t by factors of 2, then √2: ρ is flat near its
  // maximum in log t, finer steps do not pay for their eigenvalue solves.
  extension refine(extension best) const {
    const matrix block = extended_block(best.position);
    const Scalar s = state_.schur(best.position, best.position);
    for (const double factor : {2.0, std::sqrt(2.0)}) {
      for (const double direction : {factor, 1.0 / factor}) {
        int moves = 0;
        for (; moves < 8; ++moves) {
          const double t = best.t * direction;
          const double m = trial_margin(block, s, t);
          if (!(m > best.margin)) break;
          best.margin = m;
          best.t = t;
        }
        if (moves > 0) break;  // improved going this way: the other way is worse
      }
    }
    return best;
  }

  // Screens every remaining index with the first-order model
  //   new eigenvalue ≈ t,  λ_i(t) ≈ λ_i + t·c_ij,
  //   c_ij = (y_iᴴ D_S A_Sj)(A_jS x_i) / (s_j λ_i y_iᴴ x_i),
  // and searches the few best with true eigenvalues.
  extension best_extension() const {
    const Eigen::Index kk = static_cast<Eigen::Index>(state_.chosen.size());
    const Eigen::Index r = static_cast<Eigen::Index>(state_.remaining.size());
    cvector lambda;
    cmatrix x;
    stop_.check("the stabilizer search");
    const matrix block = a_(state_.chosen, state_.chosen);
    k::eigen_decomposition(matrix(state_.d.asDiagonal() * block), lambda, x);
    const double scale = lambda.cwiseAbs().maxCoeff();
    const cmatrix yh = left_eigenvectors(x);
    const matrix a_sr = a_(state_.chosen, state_.remaining);
    const matrix a_rs = a_(state_.remaining, state_.chosen);
    const cmatrix yu = yh * (state_.d.asDiagonal() * a_sr).template cast<complex>();  // kk × r
    const cmatrix vx = a_rs.template cast<complex>() * x;                             // r × kk

    // Screen t = scale·10^(−10 … 1) in half decades. (Complex phases of d_j
    // are left to the polish: screening them here cost more than it gained.)
    constexpr int grid_points = 23;
    std::vector<extension> predictions;
    for (Eigen::Index j = 0; j < r; ++j) {
      const complex s = state_.schur(j, j);
      if (std::abs(s) <= tol_) continue;
      const int index = state_.remaining[static_cast<std::size_t>(j)];
      if (std::find(state_.banned.begin(), state_.banned.end(), index) != state_.banned.end()) {
        continue;
      }
      cvector c(kk);
      for (Eigen::Index i = 0; i < kk; ++i) c(i) = yu(i, j) * vx(j, i) / (s * lambda(i));
      extension e{-std::numeric_limits<double>::infinity(), j, scale};
      if (c.allFinite()) {
        for (int g = 0; g < grid_points; ++g) {
          const double t = scale * std::pow(10.0, -10.0 + 0.5 * g);
          const cvector moved = lambda + t * c;
          const double predicted =
              std::min(t, moved.real().minCoeff()) / std::max(t, moved.cwiseAbs().maxCoeff());
          if (predicted > e.margin) e = {predicted, j, t};
        }
      }
      // A defective block gives no usable model: rank such candidates by |s_j|.
      if (!std::isfinite(e.margin)) e.margin = -1.0 / (1.0 + std::abs(s));
      predictions.push_back(e);
    }
    std::sort(predictions.begin(), predictions.end(),
              [](const extension& p, const extension& q) { return p.margin > q.margin; });
    // Probe the best-screened candidates at their predicted t, keep the one
    // with the best true margin, and refine its t alone.
    extension best;
    const auto probed =
        std::min<std::size_t>(predictions.size(), static_cast<std::size_t>(screened_));
    for (std::size_t c = 0; c < predictions.size(); ++c) {
      if (c >= probed && best.margin > 0.0) break;  // the rest only while nothing works
      const extension e = probe(predictions[c], scale);
      if (e.margin > best.margin) best = e;
    }
    if (best.margin > 0.0) best = refine(best);
    return best;
  }

  matrix a_;
  int screened_;
  const interrupt& stop_;
  double tol_;
  builder_state state_;
};

// Candidate first indices: largest |a_jj| first.
inline std::vector<int> first_indices(const cmatrix& a, std::size_t how_many) {
  std::vector<int> order(static_cast<std::size_t>(a.rows()));
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int p, int q) { return std::abs(a(p, p)) > std::abs(a(q, q)); });
  order.resize(std::min(order.size(), how_many));
  return order;
}

template <class Scalar>
std::optional<std::pair<cvector, std::vector<int>>> build(const cmatrix& a, int screened,
                                                          const interrupt& stop,
                                                          std::string& reason) {
  // A different start is rarely needed; try a few before reporting failure.
  for (const int first : first_indices(a, 3)) {
    greedy_builder<Scalar> builder(a, screened, stop);
    if (builder.run(first, reason)) return std::make_pair(builder.diagonal(), builder.ordering());
  }
  return std::nullopt;
}

extern template std::optional<std::pair<cvector, std::vector<int>>> build<double>(const cmatrix&,
                                                                                  int,
                                                                                  const interrupt&,
                                                                                  std::string&);
extern template std::optional<std::pair<cvector, std::vector<int>>> build<complex>(const cmatrix&,
                                                                                   int,
                                                                                   const interrupt&,
                                                                                   std::string&);

}  // namespace formation::core::detail
