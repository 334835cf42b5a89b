#include "formation/core/eigenvalue_assignment.hpp"

#include <Eigen/LU>
#include <Eigen/QR>
#include <algorithm>
#include <bit>
#include <cmath>
#include <functional>
#include <numeric>
#include <optional>
#include <random>
#include <sstream>
#include <vector>

#include "eigen_kernels.hpp"
#include "formation/core/error.hpp"

namespace formation::core {
namespace {

constexpr double inf = std::numeric_limits<double>::infinity();

// ---------------------------------------------------------------- matchings

using index_vector = Eigen::Matrix<Eigen::Index, Eigen::Dynamic, 1>;
using flag_vector = Eigen::Array<bool, Eigen::Dynamic, 1>;

// Hungarian algorithm (Kuhn–Munkres with dual potentials u, v), O(n³): the
// permutation p minimising Σ_i cost(i, p_i). Returns p (row → column).
index_vector min_cost_assignment(const rmatrix& cost) {
  const Eigen::Index n = cost.rows();
  rvector u = rvector::Zero(n + 1), v = rvector::Zero(n + 1);
  index_vector p = index_vector::Zero(n + 1);  // p(j): row matched to column j (1-based)
  index_vector way = index_vector::Zero(n + 1);
  for (Eigen::Index i = 1; i <= n; ++i) {
    p(0) = i;
    Eigen::Index j0 = 0;
    rvector minv = rvector::Constant(n + 1, inf);
    flag_vector used = flag_vector::Constant(n + 1, false);
    do {
      used(j0) = true;
      const Eigen::Index i0 = p(j0);
      double delta = inf;
      Eigen::Index j1 = 0;
      for (Eigen::Index j = 1; j <= n; ++j) {
        if (used(j)) continue;
        const double reduced = cost(i0 - 1, j - 1) - u(i0) - v(j);
        if (reduced < minv(j)) {
          minv(j) = reduced;
          way(j) = j0;
        }
        if (minv(j) < delta) {
          delta = minv(j);
          j1 = j;
        }
      }
      for (Eigen::Index j = 0; j <= n; ++j) {
        if (used(j)) {
          u(p(j)) += delta;
          v(j) -= delta;
        } else {
          minv(j) -= delta;
        }
      }
      j0 = j1;
    } while (p(j0) != 0);
    do {
      const Eigen::Index j1 = way(j0);
      p(j0) = p(j1);
      j0 = j1;
    } while (j0 != 0);
  }
  index_vector row_to_col(n);
  for (Eigen::Index j = 1; j <= n; ++j) row_to_col(p(j) - 1) = j - 1;
  return row_to_col;
}

// Kuhn's augmenting path from row i over edges dist(i, j) ≤ bound.
bool augment(const rmatrix& dist, double bound, Eigen::Index i, index_vector& col_owner,
             flag_vector& seen) {
  for (Eigen::Index j = 0; j < dist.cols(); ++j) {
    if (seen(j) || dist(i, j) > bound) continue;
    seen(j) = true;
    if (col_owner(j) < 0 || augment(dist, bound, col_owner(j), col_owner, seen)) {
      col_owner(j) = i;
      return true;
    }
  }
  return false;
}

bool perfect_matching_within(const rmatrix& dist, double bound) {
  index_vector col_owner = index_vector::Constant(dist.cols(), -1);
  for (Eigen::Index i = 0; i < dist.rows(); ++i) {
    flag_vector seen = flag_vector::Constant(dist.cols(), false);
    if (!augment(dist, bound, i, col_owner, seen)) return false;
  }
  return true;
}

// ------------------------------------------------------------- the problem

struct eigen_state {
  bool ok = false;
  cvector values;   // λ_i of DA
  cmatrix vectors;  // X, DA x_i = λ_i x_i
};

// Eigen-decomposition of DA: real Schur form for real d and A, so
// that the computed spectrum is exactly conjugate-closed; complex otherwise.
// Without `vectors` only the eigenvalues (about half the cost at n = 40).
eigen_state decompose(const cmatrix& a, const cvector& d, bool real, bool vectors = true) {
  eigen_state s;
  if (real) {
    const rmatrix m = d.real().asDiagonal() * a.real();
    if (vectors) {
      detail::kernels<double>::eigen_decomposition(m, s.values, s.vectors);
    } else {
      s.values = detail::kernels<double>::eigenvalues(m);
    }
  } else {
    const cmatrix m = d.asDiagonal() * a;
    if (vectors) {
      detail::kernels<complex>::eigen_decomposition(m, s.values, s.vectors);
    } else {
      s.values = detail::kernels<complex>::eigenvalues(m);
    }
  }
  s.ok = s.values.allFinite() && s.vectors.allFinite();
  return s;
}

struct search_problem {
  const cmatrix& a;
  cvector targets;
  bool real = false;
  double scale = 1.0;   // max|μ| (1 when every target is 0)
  double accept = 0.0;  // tolerance · scale
  rvector row_norms;    // ‖row j of A‖₂
  const assignment_options& options;
};

// Merit φ(d) = min_π ‖λ(DA) − μ_π‖₂ and the minimising pairing.
double merit(const search_problem& pb, const eigen_state& s, index_vector& pairing) {
  if (!s.ok) return inf;
  const Eigen::Index n = s.values.size();
  rmatrix cost(n, n);
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = 0; i < n; ++i) cost(i, j) = std::norm(s.values(i) - pb.targets(j));
  pairing = min_cost_assignment(cost);
  double sum = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) sum += cost(i, pairing(i));
  return std::sqrt(sum);
}

// Newton step δ of J δ = −r. Complex d: the square complex system. Real d:
// the real least-squares problem [Re J; Im J] δ = −[Re r; Im r], which is
// consistent at a solution (the residuals come in conjugate pairs there),
// where Gauss–Newton is Newton. The minimum-norm solution (complete
// orthogonal decomposition) keeps the step finite when J is rank deficient.
std::optional<cvector> solve_step(const cmatrix& jac, const cvector& r, bool real) {
  if (!jac.allFinite() || !r.allFinite()) return std::nullopt;
  cvector step;
  if (real) {
    const Eigen::Index m = jac.rows();
    rmatrix jr(2 * m, jac.cols());
    jr << jac.real(), jac.imag();
    rvector rr(2 * m);
    rr << r.real(), r.imag();
    const rvector delta = Eigen::CompleteOrthogonalDecomposition<rmatrix>(jr).solve(-rr);
    step = delta.cast<complex>();
  } else {
    step = Eigen::CompleteOrthogonalDecomposition<cmatrix>(jac).solve(-r);
  }
  if (!step.allFinite()) return std::nullopt;
  return step;
}

// The eigenvalue residual r_i = λ_i − μ_π(i) with J = Y ∘ (AX)ᵀ
// (∂λ_i/∂d_j = y_i[j] (A x_i)[j]); merit φ = ‖r‖₂; converged at φ ≤ accept.
// Trial points of the line search need only eigenvalues; the eigenvectors
// are computed for the step, at accepted points only.
struct eigen_model {
  const search_problem& pb;
  struct state {
    double phi = inf;
    cvector d;
  };
  [[nodiscard]] double goal() const { return pb.accept; }
  [[nodiscard]] state evaluate(const cvector& d) const {
    index_vector pairing;
    return {merit(pb, decompose(pb.a, d, pb.real, false), pairing), d};
  }
  [[nodiscard]] std::optional<cvector> step(const state& st) const {
    const eigen_state s = decompose(pb.a, st.d, pb.real);
    index_vector pairing;
    if (!(merit(pb, s, pairing) < inf)) return std::nullopt;
    return step(s, pairing);
  }
  [[nodiscard]] std::optional<cvector> step(const eigen_state& s,
                                            const index_vector& pairing) const {
    const Eigen::Index n = s.values.size();
    Eigen::PartialPivLU<cmatrix> lu(s.vectors);
    const cmatrix y = lu.inverse();
    const cmatrix ax = pb.a * s.vectors;
    cvector r(n);
    for (Eigen::Index i = 0; i < n; ++i) r(i) = s.values(i) - pb.targets(pairing(i));
    return solve_step(y.cwiseProduct(ax.transpose()), r, pb.real);
  }
};

// Up to this n the characteristic-polynomial model backs up the eigenvalue
// one; beyond it the polynomial's coefficients are too ill-conditioned.
constexpr Eigen::Index polynomial_model_limit = 12;

// The characteristic polynomial p_d(z) = det(zI − DA) against the target's
// q(z) = Π(z − μ_k) at n points z_i = c + R e^{iπ(2i+1)/n} around the
// targets (c their mean, real for a real d, so that the points are
// conjugation-symmetric):
//   f_i(d) = (p_d(z_i) − q(z_i)) / |q(z_i)|,
//   ∂f_i/∂d_j = −p_d(z_i) [A (z_i I − DA)⁻¹]_jj / |q(z_i)|
// (Jacobi's formula with ∂(zI − DA)/∂d_j = −e_j e_jᵀ A). p_d − q has degree
// n − 1, so f = 0 exactly when the spectra agree as multisets. Unlike the
// eigenvalue residual it is smooth where eigenvalues collide: real d moving
// a real pair into a complex one, and repeated targets (Jordan blocks).
// Cost O(n⁴) per evaluation (n inverses), hence only for small n.
struct polynomial_model {
  const search_problem& pb;
  cvector points;
  cvector q_at;
  explicit polynomial_model(const search_problem& problem) : pb(problem) {
    const Eigen::Index n = pb.a.rows();
    complex c = pb.targets.mean();
    if (pb.real) c = c.real();
    const double spread = (pb.targets.array() - c).abs().maxCoeff();
    const double radius = 1.5 * spread + 0.25 * pb.scale;
    const double pi = std::acos(-1.0);
    points.resize(n);
    q_at.resize(n);
    for (Eigen::Index i = 0; i < n; ++i) {
      points(i) =
          c + std::polar(radius, pi * static_cast<double>(2 * i + 1) / static_cast<double>(n));
      q_at(i) = (points(i) - pb.targets.array()).prod();
    }
  }
  struct state {
    double phi = inf;
    cvector f;
    cmatrix jac;
  };
  [[nodiscard]] double goal() const { return pb.options.tolerance; }
  [[nodiscard]] state evaluate(const cvector& d) const {
    const Eigen::Index n = pb.a.rows();
    const cmatrix da = d.asDiagonal() * pb.a;
    state st;
    st.f.resize(n);
    st.jac.resize(n, n);
    for (Eigen::Index i = 0; i < n; ++i) {
      const cmatrix m = points(i) * cmatrix::Identity(n, n) - da;
      Eigen::PartialPivLU<cmatrix> lu(m);
      const complex p = lu.determinant();
      const cmatrix inv = lu.inverse();
      const double w = std::abs(q_at(i));
      st.f(i) = (p - q_at(i)) / w;
      for (Eigen::Index j = 0; j < n; ++j)
        st.jac(i, j) = -p * pb.a.row(j).transpose().cwiseProduct(inv.col(j)).sum() / w;
    }
    st.phi = st.f.allFinite() && st.jac.allFinite() ? st.f.norm() : inf;
    return st;
  }
  [[nodiscard]] std::optional<cvector> step(const state& st) const {
    return solve_step(st.jac, st.f, pb.real);
  }
};

// The growth guard: some |d_j|·‖row j‖ beyond growth_limit · scale.
bool runs_away(const search_problem& pb, const cvector& d) {
  return (d.cwiseAbs().cwiseProduct(pb.row_norms)).maxCoeff() > pb.options.growth_limit * pb.scale;
}

// Damped Newton from d: backtracking (t = 1, ½, ¼, … down to 2⁻¹²) until
// φ(d + tδ) < (1 − 10⁻⁴ t) φ(d), with steps no longer than 10·(‖d‖∞ + the
// start's size). Stops at φ ≤ 10⁻³·goal; when φ ≤ goal and a step gains
// less than a factor 2 (the rounding floor); when no step decreases φ; and
// when ten iterations together gain less than a factor 2 (stagnation).
template <class Model>
cvector run_newton(const search_problem& pb, const Model& model, cvector d, int iterations) {
  const double start_size = d.cwiseAbs().maxCoeff();
  auto st = model.evaluate(d);
  std::vector<double> history{st.phi};
  for (int it = 0; it < iterations && st.phi > 1e-3 * model.goal(); ++it) {
    pb.options.stop.check("eigenvalue assignment (Newton iteration)");
    const auto step = model.step(st);
    if (!step) break;
    const double length = step->cwiseAbs().maxCoeff();
    const double cap = 10.0 * (d.cwiseAbs().maxCoeff() + start_size);
    double t = length > cap ? cap / length : 1.0;
    bool accepted = false;
    double gain = 0.0;
    for (int k = 0; k <= 12 && !accepted; ++k, t *= 0.5) {
      const cvector trial = d + t * *step;
      if (runs_away(pb, trial)) continue;
      auto trial_state = model.evaluate(trial);
      if (trial_state.phi < (1.0 - 1e-4 * t) * st.phi) {
        gain = st.phi / trial_state.phi;
        d = trial;
        st = std::move(trial_state);
        accepted = true;
      }
    }
    if (!accepted || (st.phi <= model.goal() && gain < 2.0)) break;
    history.push_back(st.phi);
    if (history.size() > 10 && st.phi > 0.5 * history[history.size() - 11]) break;
  }
  return d;
}

// ------------------------------------------------------------ continuation

// Hungarian pairing of values(subset_v) with targets(subset_t): writes
// nu(t) = the value paired with target t.
void pair_subsets(const cvector& values, const std::vector<Eigen::Index>& subset_v,
                  const cvector& targets, const std::vector<Eigen::Index>& subset_t, cvector& nu) {
  const auto m = static_cast<Eigen::Index>(subset_v.size());
  rmatrix cost(m, m);
  for (Eigen::Index i = 0; i < m; ++i)
    for (Eigen::Index j = 0; j < m; ++j)
      cost(i, j) = std::norm(values(subset_v[static_cast<std::size_t>(i)]) -
                             targets(subset_t[static_cast<std::size_t>(j)]));
  const index_vector p = min_cost_assignment(cost);
  for (Eigen::Index i = 0; i < m; ++i)
    nu(subset_t[static_cast<std::size_t>(p(i))]) = values(subset_v[static_cast<std::size_t>(i)]);
}

// The start ν of the target path μ(t) = (1 − t)ν + tμ: ν_k is the
// eigenvalue of D₀A paired with μ_k. Complex d: Hungarian pairing. Real d:
// the path must stay conjugate-closed and free of collisions, so real
// eigenvalues go to real targets in sorted order (monotone paths on the
// line never cross) and upper half-plane ones to upper half-plane targets
// (and lower to lower); empty when the counts differ.
std::optional<cvector> path_start(const search_problem& pb, const cvector& values) {
  const Eigen::Index n = values.size();
  cvector nu(n);
  if (!pb.real) {
    std::vector<Eigen::Index> all(static_cast<std::size_t>(n));
    std::iota(all.begin(), all.end(), Eigen::Index{0});
    pair_subsets(values, all, pb.targets, all, nu);
    return nu;
  }
  std::vector<Eigen::Index> part_v[3], part_t[3];  // real, upper, lower
  auto side = [&](complex z, double tol) { return z.imag() > tol ? 1 : (z.imag() < -tol ? 2 : 0); };
  for (Eigen::Index k = 0; k < n; ++k) {
    part_v[side(values(k), 0.0)].push_back(k);
    part_t[side(pb.targets(k), pb.accept)].push_back(k);
  }
  for (int p = 0; p < 3; ++p)
    if (part_v[p].size() != part_t[p].size()) return std::nullopt;
  auto by_real = [](const cvector& v) {
    return [&v](Eigen::Index x, Eigen::Index y) { return v(x).real() < v(y).real(); };
  };
  std::sort(part_v[0].begin(), part_v[0].end(), by_real(values));
  std::sort(part_t[0].begin(), part_t[0].end(), by_real(pb.targets));
  for (std::size_t k = 0; k < part_v[0].size(); ++k) nu(part_t[0][k]) = values(part_v[0][k]);
  for (int p = 1; p < 3; ++p) pair_subsets(values, part_v[p], pb.targets, part_t[p], nu);
  return nu;
}

// The corrector of track: at most 5 full Newton steps from d, each of
// which must at least halve φ (Newton's contraction near a simple
// solution; otherwise the step in t was too long), until φ ≤ sub.accept.
std::optional<cvector> correct(const search_problem& sub, cvector d) {
  const eigen_model model{sub};
  eigen_state s = decompose(sub.a, d, sub.real);
  index_vector pairing;
  double phi = merit(sub, s, pairing);
  for (int it = 0; it < 5 && phi > sub.accept; ++it) {
    sub.options.stop.check("eigenvalue assignment (continuation)");
    const auto step = model.step(s, pairing);
    if (!step) return std::nullopt;
    const cvector trial = d + *step;
    eigen_state next = decompose(sub.a, trial, sub.real);
    index_vector next_pairing;
    const double next_phi = merit(sub, next, next_pairing);
    if (!(next_phi <= 0.5 * phi)) return std::nullopt;
    d = trial;
    s = std::move(next);
    pairing = std::move(next_pairing);
    phi = next_phi;
  }
  if (!(phi <= sub.accept)) return std::nullopt;
  return d;
}

// Continuation from d₀ (a solution for the targets ν = λ(D₀A)) along
// μ(t) = (1 − t)ν + tμ: at each t the secant predictor (the last two path
// points extrapolated linearly; d itself at the first step), then the
// corrector to φ ≤ 10⁻⁴·scale (the end point is polished by run_newton).
// The first step moves no target by more than 5 % of max|μ|; the step in t
// grows by half after a success (at most ¼) and halves after a failure.
// Given up below 2⁻¹⁴ or after 120 corrector attempts: the path then passes
// near a singular target set (colliding eigenvalues, or d running off to
// infinity), and another start is cheaper.
std::optional<cvector> track(const search_problem& pb, cvector d) {
  const eigen_state s0 = decompose(pb.a, d, pb.real, false);
  if (!s0.ok) return std::nullopt;
  const auto nu = path_start(pb, s0.values);
  if (!nu) return std::nullopt;
  search_problem sub = pb;
  sub.accept = 1e-4 * pb.scale;
  const double travel = (*nu - pb.targets).cwiseAbs().maxCoeff();
  double t = 0.0, dt = travel > 0.0 ? std::min(0.0625, 0.05 * pb.scale / travel) : 1.0;
  cvector velocity = cvector::Zero(d.size());  // dd/dt from the last two points
  for (int attempt = 0; t < 1.0; ++attempt) {
    if (attempt == 120) return std::nullopt;
    const double next = std::min(1.0, t + dt);
    sub.targets = (1.0 - next) * *nu + next * pb.targets;
    const cvector predicted = d + (next - t) * velocity;
    if (const auto corrected = correct(sub, predicted)) {
      velocity = (*corrected - d) / (next - t);
      d = *corrected;
      t = next;
      dt = std::min(0.25, 1.5 * dt);
    } else {
      dt *= 0.5;
      if (dt < 1.0 / 16384.0) return std::nullopt;
    }
  }
  return d;
}

// ------------------------------------------------------------------ starts

// ã_kk: a_kk, or ‖row k‖ when the diagonal entry is negligible.
cvector diagonal_scales(const search_problem& pb) {
  cvector s(pb.a.rows());
  for (Eigen::Index k = 0; k < s.size(); ++k) {
    const complex akk = pb.a(k, k);
    const double row = pb.row_norms(k) > 0.0 ? pb.row_norms(k) : 1.0;
    s(k) = std::abs(akk) > 1e-3 * row ? akk : complex(row, 0.0);
  }
  return s;
}

// d_k = μ_π(k) / ã_kk: exact when A is diagonal, and DA ≈ diag(d_k a_kk)
// when A is diagonally dominant. For real d the imaginary part is folded
// into the real one (Re μ + ½ Im μ) so that a conjugate pair starts split
// instead of at a double eigenvalue, where J is singular.
cvector pairing_start(const search_problem& pb, const index_vector& pi) {
  const cvector scales = diagonal_scales(pb);
  cvector d(pb.a.rows());
  for (Eigen::Index k = 0; k < d.size(); ++k) {
    const complex mu = pb.targets(pi(k));
    d(k) =
        pb.real ? complex((mu.real() + 0.5 * mu.imag()) / scales(k).real(), 0.0) : mu / scales(k);
  }
  return d;
}

// The random start of index k (see make_starts).
cvector random_candidate(const search_problem& pb, std::mt19937_64& rng, int k) {
  const Eigen::Index n = pb.a.rows();
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  cvector d(n);
  if (k % 2 == 0) {
    index_vector pi = index_vector::LinSpaced(n, 0, n - 1);
    std::shuffle(pi.begin(), pi.end(), rng);
    d = pairing_start(pb, pi);
    for (Eigen::Index j = 0; j < n; ++j) {
      const complex jitter =
          pb.real ? complex(unit(rng) - 0.5, 0.0) : complex(unit(rng) - 0.5, unit(rng) - 0.5);
      d(j) *= 1.0 + 0.6 * jitter;
    }
    return d;
  }
  const double two_pi = 2.0 * std::acos(-1.0);
  for (Eigen::Index j = 0; j < n; ++j) {
    const double row = pb.row_norms(j) > 0.0 ? pb.row_norms(j) : 1.0;
    const double size = pb.scale / row * (0.5 + unit(rng));
    d(j) = pb.real ? complex(unit(rng) < 0.5 ? -size : size, 0.0)
                   : std::polar(size, two_pi * unit(rng));
  }
  return d;
}

// Real d: up to 40 candidates are drawn until DA has as many real
// eigenvalues as there are real targets, so that continuation (track) can
// start from it; each costs one eigenvalue computation.
cvector random_start(const search_problem& pb, std::mt19937_64& rng, int k) {
  cvector d = random_candidate(pb, rng, k);
  if (!pb.real) return d;
  const auto real_targets = (pb.targets.imag().array().abs() <= pb.accept).count();
  for (int attempt = 0; attempt < 40; ++attempt) {
    const rmatrix m = d.real().asDiagonal() * pb.a.real();
    const cvector values = detail::kernels<double>::eigenvalues(m);
    if ((values.imag().array() == 0.0).count() == real_targets) break;
    d = random_candidate(pb, rng, k);
  }
  return d;
}

// Starts, in order: targets in the given order; sorted by real part
// against the diagonal sorted by real part; the same reversed; then, from
// the seeded generator, alternately a random pairing perturbed by up to
// 30 % and a random d with |d_k| = scale/‖row k‖ · U(½, 3/2) and a random
// phase (a random sign for real d).
std::vector<cvector> make_starts(const search_problem& pb) {
  const Eigen::Index n = pb.a.rows();
  std::vector<cvector> starts;
  const index_vector identity = index_vector::LinSpaced(n, 0, n - 1);
  starts.push_back(pairing_start(pb, identity));
  index_vector by_target = identity, by_diagonal = identity;
  std::sort(by_target.begin(), by_target.end(), [&](Eigen::Index x, Eigen::Index y) {
    return pb.targets(x).real() < pb.targets(y).real();
  });
  std::sort(by_diagonal.begin(), by_diagonal.end(),
            [&](Eigen::Index x, Eigen::Index y) { return pb.a(x, x).real() < pb.a(y, y).real(); });
  index_vector sorted(n), reversed(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    sorted(by_diagonal(k)) = by_target(k);
    reversed(by_diagonal(k)) = by_target(n - 1 - k);
  }
  starts.push_back(pairing_start(pb, sorted));
  starts.push_back(pairing_start(pb, reversed));
  std::mt19937_64 rng(pb.options.seed);
  for (int k = 0; static_cast<int>(starts.size()) < pb.options.max_starts; ++k)
    starts.push_back(random_start(pb, rng, k));
  while (static_cast<int>(starts.size()) > pb.options.max_starts) starts.pop_back();
  return starts;
}

// ------------------------------------------------------------------ search

// κ₂ of the eigenvector matrix with unit columns.
double eigenvector_condition(const eigen_state& s) {
  cmatrix x = s.vectors;
  for (Eigen::Index j = 0; j < x.cols(); ++j) {
    const double norm = x.col(j).norm();
    if (norm == 0.0) return inf;
    x.col(j) /= norm;
  }
  return condition_number(x);
}

struct search_outcome {
  std::optional<assignment> found;
  double best_residual = inf;
  int starts_tried = 0;
};

// The largest number of targets within accept of one of them.
int target_multiplicity(const search_problem& pb) {
  int most = 1;
  for (Eigen::Index k = 0; k < pb.targets.size(); ++k) {
    const auto near = ((pb.targets.array() - pb.targets(k)).abs() <= pb.accept).count();
    most = std::max(most, static_cast<int>(near));
  }
  return most;
}

struct verdict {
  double residual = inf;
  std::optional<assignment> accepted;
};

// Recomputes eig(DA) from d and accepts d when the matching distance is at
// most pb.accept; with a target of multiplicity m > 1, at most
// max(accept, tolerance^(1/m)·scale) provided the polynomial residual
// max_i |f_i| (polynomial_model) is at most the tolerance: the computed
// eigenvalues of a multiplicity-m cluster carry an error of order
// (ε‖DA‖)^(1/m) however exact d is.
verdict judge(const search_problem& pb, const cvector& d, int multiplicity) {
  verdict v;
  const eigen_state s = decompose(pb.a, d, pb.real);
  if (!s.ok) return v;
  v.residual = matching_distance(s.values, pb.targets);
  std::optional<double> poly;
  if (pb.a.rows() <= polynomial_model_limit) {
    const auto st = polynomial_model(pb).evaluate(d);
    poly = st.f.allFinite() ? st.f.cwiseAbs().maxCoeff() : inf;
  }
  double bound = pb.accept;
  if (multiplicity > 1 && poly && *poly <= pb.options.tolerance) {
    bound = std::max(bound, std::pow(pb.options.tolerance, 1.0 / multiplicity) * pb.scale);
  }
  if (!(v.residual <= bound)) return v;
  v.accepted =
      assignment{d, pb.real, v.residual, eigenvector_condition(s), 0, 0, multiplicity, poly};
  return v;
}

// One start: continuation from it (track) polished by the eigenvalue
// model; when that fails, the damped eigenvalue model from the start
// itself; when that fails too and n is small, the polynomial model from
// where it stopped, then the eigenvalue model again to polish (quadratic
// once near a simple solution).
verdict solve_from(const search_problem& pb, const cvector& start, int multiplicity) {
  const eigen_model eig{pb};
  const int iterations = pb.options.max_iterations;
  verdict best;
  if (const auto tracked = track(pb, start)) {
    best = judge(pb, run_newton(pb, eig, *tracked, iterations), multiplicity);
    if (best.accepted) return best;
  }
  const cvector first = run_newton(pb, eig, start, iterations);
  verdict direct = judge(pb, first, multiplicity);
  if (direct.accepted) return direct;
  best.residual = std::min(best.residual, direct.residual);
  if (pb.a.rows() > polynomial_model_limit) return best;
  const cvector second = run_newton(pb, polynomial_model(pb), first, iterations);
  verdict polished = judge(pb, run_newton(pb, eig, second, iterations), multiplicity);
  if (polished.accepted) return polished;
  verdict plain = judge(pb, second, multiplicity);
  plain.residual = std::min({plain.residual, polished.residual, best.residual});
  return plain;
}

search_outcome search(const search_problem& pb) {
  search_outcome out;
  const int multiplicity = target_multiplicity(pb);
  std::vector<cvector> solutions;
  for (const cvector& start : make_starts(pb)) {
    ++out.starts_tried;
    verdict v = solve_from(pb, start, multiplicity);
    out.best_residual = std::min(out.best_residual, v.residual);
    if (!v.accepted) continue;
    const cvector& d = v.accepted->d;
    const bool seen = std::any_of(solutions.begin(), solutions.end(), [&](const cvector& other) {
      return (other - d).cwiseAbs().maxCoeff() <= 1e-6 * d.cwiseAbs().maxCoeff();
    });
    if (seen) continue;
    solutions.push_back(d);
    if (!out.found || v.accepted->condition < out.found->condition) out.found = v.accepted;
    if (static_cast<int>(solutions.size()) >= pb.options.enough_solutions) break;
  }
  if (out.found) {
    out.found->starts_tried = out.starts_tried;
    out.found->solutions_found = static_cast<int>(solutions.size());
  }
  return out;
}

// --------------------------------------------------------- principal minors

// Principal minors are enumerated (2ⁿ − 1 determinants) up to this n.
constexpr int minor_enumeration_limit = 12;

// |det A_S| ≤ 10⁻¹² · Π_{j∈S} ‖A_S e_j‖ (relative to Hadamard's bound).
bool minor_vanishes(const cmatrix& a, unsigned mask) {
  index_vector idx(std::popcount(mask));
  Eigen::Index m = 0;
  for (Eigen::Index k = 0; k < a.rows(); ++k)
    if (mask & (1U << k)) idx(m++) = k;
  cmatrix sub(m, m);
  for (Eigen::Index j = 0; j < m; ++j)
    for (Eigen::Index i = 0; i < m; ++i) sub(i, j) = a(idx(i), idx(j));
  double hadamard = 1.0;
  for (Eigen::Index j = 0; j < m; ++j) hadamard *= sub.col(j).norm();
  return std::abs(Eigen::FullPivLU<cmatrix>(sub).determinant()) <= 1e-12 * hadamard;
}

std::string subset_text(unsigned mask, Eigen::Index n) {
  std::ostringstream out;
  out << "{";
  bool first = true;
  for (Eigen::Index k = 0; k < n; ++k) {
    if (!(mask & (1U << k))) continue;
    out << (first ? "" : ", ") << k;
    first = false;
  }
  out << "}";
  return out.str();
}

// e_k(v) for k = 0..n (coefficients of Π(z + v_i), highest power first).
cvector elementary_symmetric(const cvector& v) {
  cvector e = cvector::Zero(v.size() + 1);
  e(0) = 1.0;
  for (Eigen::Index i = 0; i < v.size(); ++i)
    for (Eigen::Index k = i + 1; k >= 1; --k) e(k) += v(i) * e(k - 1);
  return e;
}

// The coefficient of λ^(n−k) in det(λI − DA) is (−1)^k Σ_{|S|=k} d_S det A_S.
// When every size-k principal minor vanishes it is 0 for every D, so the
// targets need e_k(μ) = 0; a clearly nonzero e_k(μ) proves impossibility.
// Size n is checked for any n (A singular, via its condition number), every
// size when n ≤ minor_enumeration_limit, size 1 (the diagonal) otherwise.
std::optional<std::string> impossibility(const cmatrix& a, const cvector& mu) {
  const Eigen::Index n = a.rows();
  const cvector e = elementary_symmetric(mu);
  const cvector e_abs = elementary_symmetric(mu.cwiseAbs().cast<complex>());
  flag_vector all_vanish = flag_vector::Constant(n + 1, true);
  if (n <= minor_enumeration_limit) {
    for (unsigned mask = 1; mask < (1U << n); ++mask)
      if (!minor_vanishes(a, mask)) all_vanish(std::popcount(mask)) = false;
  } else {
    const double tol = 1e-12 * a.cwiseAbs().maxCoeff();
    all_vanish.setConstant(false);
    all_vanish(1) = a.diagonal().cwiseAbs().maxCoeff() <= tol;
    all_vanish(n) = condition_number(a) > 1e12;
  }
  for (Eigen::Index k = 1; k <= n; ++k) {
    if (!all_vanish(k)) continue;
    if (std::abs(e(k)) <= 1e-8 * std::abs(e_abs(k))) continue;
    std::ostringstream msg;
    msg << "every principal minor of size " << k << " of inverse(Phi) vanishes, so e_" << k
        << "(eig(DA)) = sum over |S| = " << k << " of d_S det A_S = 0 for every diagonal D, "
        << "but e_" << k << " of the targets is " << e(k);
    return msg.str();
  }
  return std::nullopt;
}

// What can be said cheaply after a failed search.
std::string minor_diagnosis(const cmatrix& a) {
  const Eigen::Index n = a.rows();
  if (n > minor_enumeration_limit) return "";
  std::vector<unsigned> vanishing;
  for (unsigned mask = 1; mask < (1U << n); ++mask)
    if (minor_vanishes(a, mask)) vanishing.push_back(mask);
  std::ostringstream out;
  if (vanishing.empty()) {
    out << "; every principal minor of inverse(Phi) is nonzero, so complex solutions exist "
           "(Friedland 1977)";
    return out.str();
  }
  out << "; principal minor" << (vanishing.size() > 1 ? "s " : " ");
  for (std::size_t k = 0; k < std::min<std::size_t>(vanishing.size(), 4); ++k)
    out << (k ? ", " : "") << subset_text(vanishing[k], n);
  if (vanishing.size() > 4) out << " and " << vanishing.size() - 4 << " more";
  out << " (0-based rows/columns) of inverse(Phi) vanish" << (vanishing.size() > 1 ? "" : "es")
      << ": some spectra are then unreachable, or reachable only as ‖d‖ → ∞";
  return out.str();
}

std::string failure_text(const char* what, const search_outcome& o, double accept) {
  std::ostringstream msg;
  msg << "Newton for a " << what << " d from " << o.starts_tried
      << " starts did not converge: the best matching distance reached is " << o.best_residual
      << " against the accepted " << accept;
  return msg.str();
}

void check_options(const assignment_options& o) {
  if (!(std::isfinite(o.tolerance) && o.tolerance > 0.0))
    throw precondition_error("tolerance", "tolerance must be a finite positive number");
  if (o.max_starts < 1) throw precondition_error("max_starts", "max_starts must be at least 1");
  if (o.max_iterations < 1)
    throw precondition_error("max_iterations", "max_iterations must be at least 1");
  if (o.enough_solutions < 1)
    throw precondition_error("enough_solutions", "enough_solutions must be at least 1");
  if (!(o.growth_limit > 1.0))
    throw precondition_error("growth_limit", "growth_limit must exceed 1");
}

}  // namespace

double matching_distance(const cvector& a, const cvector& b) {
  if (a.size() != b.size())
    throw precondition_error("b", "matching_distance needs two multisets of the same size");
  const Eigen::Index n = a.size();
  if (n == 0) return 0.0;
  rmatrix dist(n, n);
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = 0; i < n; ++i) dist(i, j) = std::abs(a(i) - b(j));
  std::vector<double> values(dist.data(), dist.data() + dist.size());
  std::sort(values.begin(), values.end());
  values.erase(std::unique(values.begin(), values.end()), values.end());
  // The answer is one of the distances: the smallest with a perfect matching.
  std::size_t lo = 0, hi = values.size() - 1;
  while (lo < hi) {
    const std::size_t mid = lo + (hi - lo) / 2;
    if (perfect_matching_within(dist, values[mid]))
      hi = mid;
    else
      lo = mid + 1;
  }
  return values[lo];
}

std::string_view to_string(assignment_failure kind) noexcept {
  switch (kind) {
    case assignment_failure::proved_impossible:
      return "proved_impossible";
    case assignment_failure::no_real_solution_found:
      return "no_real_solution_found";
    case assignment_failure::not_found:
      return "not_found";
  }
  return "unknown";
}

eigenvalue_assignment assign_eigenvalues(const cmatrix& inverse, const cvector& targets,
                                         const assignment_options& options) {
  require_square(inverse, "inverse");
  require_finite(inverse, "inverse");
  if (targets.size() != inverse.rows()) {
    throw precondition_error("targets", "targets must list n = " + std::to_string(inverse.rows()) +
                                            " eigenvalues, got " + std::to_string(targets.size()));
  }
  require_finite(targets, "targets");
  check_options(options);
  options.stop.check("eigenvalue assignment (impossibility check)");
  if (auto reason = impossibility(inverse, targets)) {
    return no_assignment{assignment_failure::proved_impossible, *reason, inf, 0};
  }
  const double largest = targets.cwiseAbs().maxCoeff();
  const double scale = largest > 0.0 ? largest : 1.0;
  search_problem pb{
      inverse, targets, false, scale, options.tolerance * scale, inverse.rowwise().norm(), options};
  // A real d gives a real DA, whose spectrum is conjugate-closed: only then
  // is a real d worth looking for.
  const bool conjugate_closed =
      is_real(inverse) && matching_distance(targets, targets.conjugate()) <= pb.accept;
  int starts = 0;
  double best = inf;
  std::string real_failure;
  if (conjugate_closed) {
    pb.real = true;
    search_outcome real = search(pb);
    if (real.found) return *real.found;
    starts = real.starts_tried;
    best = real.best_residual;
    real_failure = failure_text("real", real, pb.accept) +
                   " (a real A with a conjugate-closed spectrum need not have a real solution)";
    if (!options.allow_complex_for_real) {
      return no_assignment{assignment_failure::no_real_solution_found,
                           real_failure + minor_diagnosis(inverse), best, starts};
    }
    pb.real = false;
  }
  search_outcome cplx = search(pb);
  if (cplx.found) {
    cplx.found->starts_tried += starts;
    return *cplx.found;
  }
  std::string reason = failure_text("complex", cplx, pb.accept);
  if (!real_failure.empty()) reason = real_failure + "; " + reason;
  return no_assignment{assignment_failure::not_found, reason + minor_diagnosis(inverse),
                       std::min(best, cplx.best_residual), starts + cplx.starts_tried};
}

}  // namespace formation::core
