#pragma once
// Internal: the constructive step of docs/mathematics.md §3 with a greedy ordering,
// backtracking and first-order screening. Instantiated for real and complex
// scalars in greedy_builder_{real,complex}.cpp (they compile in parallel).
#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <numeric>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "arrowhead.hpp"
#include "eigen_kernels.hpp"
#include "formation/core/interrupt.hpp"
#include "formation/core/spectrum.hpp"
#include "formation/core/transform_analysis.hpp"
#include "search_backtracking.hpp"

namespace formation::core::detail {

// One candidate extension of the ordering: the remaining index at `position`
// with d = t / s, where s is its Schur pivot; `ratio` is ρ of the extended block.
// `roots` holds the eigenvalues of the extended block when they came from
// its arrowhead form (`model`), and is empty when they came from an
// eigen-solve.
struct extension {
  double ratio = -std::numeric_limits<double>::infinity();
  Eigen::Index position = -1;
  double t = 0.0;
  cvector roots;
  arrowhead model;
};

// Trial steps that extend a block of at least this size are evaluated from
// the arrowhead form (docs/stabilizers.md §7): below it an eigen-solve costs
// little more than the Aberth sweeps.
inline constexpr Eigen::Index arrowhead_from_block_size = 16;

// How a trial step's eigenvalues are found: from the arrowhead form of the
// extended block in O(k²) (arrowhead.hpp), with an eigen-solve where that
// iteration does not settle, or by an O(k³) eigen-solve every time.
enum class trial_method { arrowhead, eigen_solve };

// The constructive step of docs/mathematics.md §3, with a greedy choice of the next index.
// State: the chosen indices S (in order) with D_S A_SS stable, and the Schur
// complement of A_SS over the remaining indices, whose diagonal holds every
// candidate pivot s_j = a_jj − A_jS A_SS⁻¹ A_Sj.
template <class Scalar>
class greedy_builder {
  using k = kernels<Scalar>;
  using matrix = typename k::matrix;
  using vector = typename k::vector;

 public:
  greedy_builder(const cmatrix& inverse, int screened, const interrupt& stop, trial_method method)
      : a_(k::from(inverse)),
        screened_(std::max(1, screened)),
        stop_(stop),
        method_(method),
        tol_(zero_pivot_tolerance(a_.cwiseAbs().maxCoeff(), static_cast<int>(a_.rows()))) {
    state_.remaining.resize(static_cast<std::size_t>(a_.rows()));
    std::iota(state_.remaining.begin(), state_.remaining.end(), 0);
    state_.schur = a_;
  }

  // Runs the construction from the index `first`; false (with reason) if
  // stuck. A step whose ρ collapses steps back (search_backtracking.hpp).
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
      // A block whose spectrum, solved afresh, is not stable (its arrowhead
      // roots were wrong) counts as a step that found nothing.
      ensure_spectrum();
      const extension best = state_.ratio > 0.0 ? best_extension() : extension{};
      const bool stuck = best.position < 0 || !(best.ratio > 0.0);
      const bool collapsed = best.ratio < collapse_ratio * state_.ratio;
      const step_verdict verdict =
          judge_step(state_, history, backtracks_left, stuck, collapsed, reason);
      if (verdict == step_verdict::stuck) return false;
      if (verdict == step_verdict::stepped_back) continue;
      append(best.position, Scalar(best.t) / state_.schur(best.position, best.position),
             best.ratio);
      if (best.roots.size() > 0) update_spectrum(best, history.back());
      exact_step_ = false;
      if (best.roots.size() > 0 && !state_.spectral) {
        // The arrowhead's eigenvectors failed their residual test, so its
        // roots are in doubt: an eigen-solve decides, and a step much worse
        // than its roots said is taken again with eigen-solves.
        ensure_spectrum();
        state_.ratio = eigenvalue_ratio(state_.lambda);
        if (state_.ratio < confirm_ratio * best.ratio) {
          state_ = std::move(history.back());
          history.pop_back();
          exact_step_ = true;
          continue;
        }
      }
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
  // True when an eigen-solve of D A finds the spectrum the search claims
  // stable: the arrowhead roots of the last steps were right.
  [[nodiscard]] bool confirmed() const {
    stop_.check("the stabilizer search");
    const vector d = k::from(diagonal());
    return eigenvalue_ratio(k::eigenvalues(matrix(d.asDiagonal() * a_))) > 0.0;
  }

 private:
  struct builder_state {
    std::vector<int> chosen;     // S, in order
    std::vector<int> remaining;  // the other indices, in the order of schur's rows
    std::vector<int> banned;     // indices not to be chosen next (after a backtrack)
    vector d;                    // d over S, in the order of `chosen`
    matrix schur;                // Schur complement of A_SS over `remaining`
    double ratio = 1.0;          // ρ of D_S A_SS
    // D_S A_SS = x diag(lambda) y with y = x⁻¹, when `spectral` is set.
    cvector lambda;
    cmatrix x;
    cmatrix y;
    bool spectral = false;
    double condition = 1.0;  // basis_condition(x, y)
  };

  // ‖x‖_F ‖y‖_F / m, 1 for a unitary x: the arrowhead's roots are as
  // accurate as this times the rounding of u and v allows.
  static double basis_condition(const cmatrix& x, const cmatrix& y) {
    return x.norm() * y.norm() / static_cast<double>(std::max<Eigen::Index>(1, x.rows()));
  }

  void append(Eigen::Index position, Scalar d, double ratio) {
    builder_state& st = state_;
    st.chosen.push_back(st.remaining[static_cast<std::size_t>(position)]);
    st.d.conservativeResize(st.d.size() + 1);
    st.d(st.d.size() - 1) = d;
    st.ratio = ratio;
    st.banned.clear();
    st.spectral = false;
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

  // The eigen-decomposition of D_S A_SS, solved afresh unless the last step
  // carried it over from the arrowhead form.
  void ensure_spectrum() {
    if (state_.spectral) return;
    stop_.check("the stabilizer search");
    const matrix block = a_(state_.chosen, state_.chosen);
    k::eigen_decomposition(matrix(state_.d.asDiagonal() * block), state_.lambda, state_.x);
    state_.y = left_eigenvectors(state_.x);
    state_.spectral = true;
    state_.condition = basis_condition(state_.x, state_.y);
  }

  // The eigenvalues of diag(d_S, t/s) A over S ∪ {j} for the candidate `e`
  // at its t: from its arrowhead form when the method allows and the
  // iteration settles (started from `start`, or from the first-order model),
  // else by an eigen-solve. Sets e.ratio and e.roots.
  void evaluate(extension& e, const cvector* start = nullptr) const {
    stop_.check("the stabilizer search");
    const Scalar s = state_.schur(e.position, e.position);
    if (method_ == trial_method::arrowhead && !exact_step_ &&
        e.model.lambda.size() >= arrowhead_from_block_size &&
        state_.condition <= max_basis_condition) {
      e.model.delta = complex(Scalar(e.t) / s);
      const cvector first_order = first_order_roots(e.model, s, e.t);
      if (auto roots = arrowhead_eigenvalues(e.model, start ? *start : first_order)) {
        e.ratio = eigenvalue_ratio(*roots);
        e.roots = std::move(*roots);
        return;
      }
    }
    const matrix block = extended_block(e.position);
    const Eigen::Index m = block.rows();
    vector dd(m);
    dd.head(m - 1) = state_.d;
    dd(m - 1) = Scalar(e.t) / s;
    e.ratio = eigenvalue_ratio(k::eigenvalues(matrix(dd.asDiagonal() * block)));
    e.roots.resize(0);
  }

  // λ_i + t c_i and t: the first-order model of the screen below.
  cvector first_order_roots(const arrowhead& model, Scalar s, double t) const {
    const Eigen::Index kk = model.lambda.size();
    cvector z(kk + 1);
    for (Eigen::Index i = 0; i < kk; ++i) {
      z(i) = model.lambda(i) + t * model.u(i) * model.v(i) / (complex(s) * model.lambda(i));
    }
    z(kk) = t;
    return z;
  }

  // The block A over S ∪ {j} for the candidate at `position`.
  matrix extended_block(Eigen::Index position) const {
    std::vector<int> indices = state_.chosen;
    indices.push_back(state_.remaining[static_cast<std::size_t>(position)]);
    return a_(indices, indices);
  }

  // True margin at the predicted τ; where that is not positive, smaller t
  // (the new eigenvalue ≈ t and the old ones move by O(t): small enough
  // always works, docs/mathematics.md §3).
  extension probe(extension e, double scale) const {
    evaluate(e);
    for (int shrink = 0; shrink < 12 && !(e.ratio > 0.0) && e.t > 1e-15 * scale; ++shrink) {
      e.t /= 30.0;
      evaluate(e);
    }
    return e;
  }

  // Local refinement of t by factors of 2, then √2: ρ is flat near its
  // maximum in log t, finer steps do not pay for their eigenvalue solves.
  // Each arrowhead iteration starts from the roots of the step before.
  extension refine(extension best) const {
    for (const double factor : {2.0, std::sqrt(2.0)}) {
      for (const double direction : {factor, 1.0 / factor}) {
        int moves = 0;
        for (; moves < 8; ++moves) {
          extension trial = best;
          trial.t = best.t * direction;
          evaluate(trial, best.roots.size() > 0 ? &best.roots : nullptr);
          if (!(trial.ratio > best.ratio)) break;
          best = std::move(trial);
        }
        if (moves > 0) break;  // improved going this way: the other way is worse
      }
    }
    return best;
  }

  // The eigen-decomposition of the block just extended by `chosen`, from the
  // arrowhead's eigenvectors: x' = diag(x, 1) V and y' = W diag(y, 1). Kept
  // only when it passes a residual test on D_S A_SS; otherwise the next step
  // solves afresh.
  void update_spectrum(const extension& chosen, const builder_state& before) {
    if (!before.spectral) return;
    const arrowhead_basis basis = arrowhead_eigenvectors(chosen.model, chosen.roots);
    const Eigen::Index kk = before.x.rows();
    const Eigen::Index m = kk + 1;
    cmatrix x(m, m);
    x.topRows(kk).noalias() = before.x * basis.right.topRows(kk);
    x.row(kk) = basis.right.row(kk);
    cmatrix y(m, m);
    y.leftCols(kk).noalias() = basis.left.leftCols(kk) * before.y;
    y.col(kk) = basis.left.col(kk);
    // The residuals M x' − x' Λ' and y' M − Λ' y' applied to a test vector
    // of unit entries with varied phases: O(k²) instead of two products.
    const matrix closed_loop = state_.d.asDiagonal() * a_(state_.chosen, state_.chosen);
    cvector test_vector(m);  // phases stepped by the golden angle
    for (Eigen::Index i = 0; i < m; ++i) {
      test_vector(i) = std::polar(1.0, 2.399963 * static_cast<double>(i));
    }
    const double size = closed_loop.norm();
    const cvector xp = x * test_vector;
    const cvector right =
        closed_loop.template cast<complex>() * xp - x * chosen.roots.cwiseProduct(test_vector);
    const cvector yp = y.transpose() * test_vector;
    const cvector left = closed_loop.transpose().template cast<complex>() * yp -
                         y.transpose() * chosen.roots.cwiseProduct(test_vector);
    if (!(right.norm() <= residual_tolerance * size * xp.norm()) ||
        !(left.norm() <= residual_tolerance * size * yp.norm())) {
      return;
    }
    state_.condition = basis_condition(x, y);
    state_.lambda = chosen.roots;
    state_.x = std::move(x);
    state_.y = std::move(y);
    state_.spectral = true;
  }

  // Screens every remaining index with the first-order model
  //   new eigenvalue ≈ t,  λ_i(t) ≈ λ_i + t·c_ij,
  //   c_ij = (y_iᴴ D_S A_Sj)(A_jS x_i) / (s_j λ_i y_iᴴ x_i),
  // and searches the few best with true eigenvalues.
  extension best_extension() {
    const Eigen::Index kk = static_cast<Eigen::Index>(state_.chosen.size());
    const Eigen::Index r = static_cast<Eigen::Index>(state_.remaining.size());
    const cvector& lambda = state_.lambda;
    const double scale = lambda.cwiseAbs().maxCoeff();
    const matrix a_sr = a_(state_.chosen, state_.remaining);
    const matrix a_rs = a_(state_.remaining, state_.chosen);
    const cmatrix yu = product(state_.y, matrix(state_.d.asDiagonal() * a_sr));  // kk × r
    const cmatrix vx = product(a_rs, state_.x);                                  // r × kk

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
      extension e{-std::numeric_limits<double>::infinity(), j, scale, {}, {}};
      if (c.allFinite()) {
        for (int g = 0; g < grid_points; ++g) {
          const double t = scale * std::pow(10.0, -10.0 + 0.5 * g);
          const cvector moved = lambda + t * c;
          const double predicted = std::min(t, moved.real().minCoeff()) /
                                   std::max(t, std::sqrt(moved.cwiseAbs2().maxCoeff()));
          if (predicted > e.ratio) e.ratio = predicted, e.t = t;
        }
      }
      // A defective block gives no usable model: rank such candidates by |s_j|.
      if (!std::isfinite(e.ratio)) e.ratio = -1.0 / (1.0 + std::abs(s));
      predictions.push_back(std::move(e));
    }
    std::sort(predictions.begin(), predictions.end(),
              [](const extension& p, const extension& q) { return p.ratio > q.ratio; });
    // Probe the best-screened candidates at their predicted t, keep the one
    // with the best true margin, and refine its t alone.
    extension best;
    const auto probed =
        std::min<std::size_t>(predictions.size(), static_cast<std::size_t>(screened_));
    for (std::size_t c = 0; c < predictions.size(); ++c) {
      if (c >= probed && best.ratio > 0.0) break;  // the rest only while nothing works
      extension candidate = predictions[c];
      if (method_ == trial_method::arrowhead) {
        const Eigen::Index j = candidate.position;
        const int index = state_.remaining[static_cast<std::size_t>(j)];
        candidate.model = arrowhead{lambda, yu.col(j), vx.row(j).transpose(), complex(0.0),
                                    complex(Scalar(a_(index, index)))};
      }
      extension e = probe(std::move(candidate), scale);
      if (e.ratio > best.ratio) best = std::move(e);
    }
    if (best.ratio > 0.0) best = refine(std::move(best));
    return best;
  }

  static constexpr double residual_tolerance = 1e-10;
  static constexpr double confirm_ratio = 0.5;
  // Past this condition of the eigenbasis trial steps are eigen-solved: the
  // arrowhead's roots would carry errors of 1e8 ε and more.
  static constexpr double max_basis_condition = 1e6;

  matrix a_;
  int screened_;
  const interrupt& stop_;
  trial_method method_;
  bool exact_step_ = false;  // the next step evaluates its trials by eigen-solves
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
  // Large blocks evaluate trial steps from their arrowhead form; a result
  // that an eigen-solve does not confirm as stable, or a search that is
  // stuck, is redone with eigen-solves for every trial.
  const trial_method fast =
      a.rows() > arrowhead_from_block_size ? trial_method::arrowhead : trial_method::eigen_solve;
  for (const int first : first_indices(a, 3)) {
    for (const trial_method method : {fast, trial_method::eigen_solve}) {
      greedy_builder<Scalar> builder(a, screened, stop, method);
      if (builder.run(first, reason) &&
          (method == trial_method::eigen_solve || builder.confirmed())) {
        return std::make_pair(builder.diagonal(), builder.ordering());
      }
      if (method == trial_method::eigen_solve) break;
    }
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
