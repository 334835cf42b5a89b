// Design objectives (objectives.hpp): every figure against an independent
// computation in this file: RK4 integration of the LQ cost, Lyapunov
// equations solved as dense Kronecker systems, central finite differences,
// a brute scan over the scale, closed forms for diagonal loops, and a dense
// sweep of ‖e^{−Kt}‖₂ (Eigen's MatrixFunctions).
#include "formation/core/objectives.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <string>
#include <unsupported/Eigen/MatrixFunctions>
#include <variant>
#include <vector>

#include "chain_start.hpp"
#include "formation/core/interrupt.hpp"
#include "formation/core/stabilizer.hpp"
#include "formation/core/transform.hpp"
#include "formation/core/transform_analysis.hpp"
#include "objectives_detail.hpp"
#include "support/lyapunov_reference.hpp"
#include "support/test_support.hpp"

namespace {

using namespace formation::core;
using namespace formation::test;
using Eigen::MatrixXcd;
using Eigen::VectorXcd;

constexpr double inf = std::numeric_limits<double>::infinity();

MatrixXcd random_real(std::mt19937_64& rng, Eigen::Index n) {
  MatrixXcd a(n, n);
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = 0; i < n; ++i) a(i, j) = uniform(rng, -1.0, 1.0);
  return a;
}

double kronecker_surrogate(const MatrixXcd& k) {
  const Eigen::Index n = k.rows();
  const MatrixXcd p = kronecker_lyapunov(k, 2.0 * MatrixXcd::Identity(n, n));
  return std::log(p.trace().real()) + std::log(p.inverse().trace().real());
}

// Σ_i ∫₀^T ‖e‖² + r‖K e‖² dt along ė = −K e, e(0) = e_i, by classical RK4 on
// the state augmented with the running cost; T where ‖e‖ has fallen by 1e-9.
double rk4_lq_cost(const MatrixXcd& k, double r) {
  const Eigen::Index n = k.rows();
  const double decay = reference_eigenvalues(k).real().minCoeff();
  const double norm = Eigen::JacobiSVD<MatrixXcd>(k).singularValues()(0);
  const double h = 0.002 / norm;
  const double horizon = 30.0 / decay;
  double total = 0.0;
  auto integrand = [&](const VectorXcd& e) { return e.squaredNorm() + r * (k * e).squaredNorm(); };
  for (Eigen::Index i = 0; i < n; ++i) {
    VectorXcd e = VectorXcd::Unit(n, i);
    double cost = 0.0;
    for (double t = 0.0; t < horizon; t += h) {
      const VectorXcd k1 = -k * e;
      const VectorXcd e2 = e + 0.5 * h * k1;
      const VectorXcd k2 = -k * e2;
      const VectorXcd e3 = e + 0.5 * h * k2;
      const VectorXcd k3 = -k * e3;
      const VectorXcd e4 = e + h * k3;
      const VectorXcd k4 = -k * e4;
      cost += h / 6.0 * (integrand(e) + 2.0 * integrand(e2) + 2.0 * integrand(e3) + integrand(e4));
      e += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    total += cost;
  }
  return total;
}

double norm2(const MatrixXcd& m) { return Eigen::JacobiSVD<MatrixXcd>(m).singularValues()(0); }

// max_t ‖e^{−Kt}‖₂ over a geometric grid from 1e-3/‖K‖ to 40/decay_rate(K)
// (the peak of a stable loop lies between the two time scales), `points` points.
double swept_peak(const MatrixXcd& k, int points) {
  const double decay = reference_eigenvalues(k).real().minCoeff();
  const double t0 = 1e-3 / norm2(k);
  const double t1 = 40.0 / decay;
  double peak = 1.0;
  for (int i = 0; i <= points; ++i) {
    const double t = t0 * std::pow(t1 / t0, static_cast<double>(i) / points);
    peak = std::max(peak, norm2(MatrixXcd(-k * t).exp()));
  }
  return peak;
}

VectorXcd stabilizing_d(const transform& t) {
  const auto result = stabilize_single(t);
  const auto* s = std::get_if<single_stabilizer>(&result);
  if (s == nullptr) ADD_FAILURE() << "stabilize_single failed";
  return s != nullptr ? s->d : VectorXcd::Ones(t.size());
}

struct small_loop {
  std::string name;
  MatrixXcd a;
  VectorXcd d;
  std::vector<int> pairing;
};

// Random real and complex A with the stabilizer's d, with the identity pairing
// and with d re-indexed for a pairing σ (K keeps its columns: d'_k = d_{σ(k)},
// A'_{:,k} = A_{:,σ(k)}, so A'·D'·P = A·D).
std::vector<small_loop> small_loops() {
  std::mt19937_64 rng(20240612);
  std::vector<small_loop> loops;
  for (int n : {3, 5}) {
    for (bool complex_entries : {false, true}) {
      const MatrixXcd a = complex_entries ? random_cmatrix(rng, n, n) : random_real(rng, n);
      const auto result = stabilize_single(a);
      const auto* s = std::get_if<single_stabilizer>(&result);
      if (s == nullptr) continue;
      const std::string name = "n=" + std::to_string(n) + (complex_entries ? " complex" : " real");
      loops.push_back({name, a, s->d, {}});
      std::vector<int> sigma(static_cast<std::size_t>(n));
      for (int k = 0; k < n; ++k) sigma[static_cast<std::size_t>(k)] = (k + 1) % n;
      MatrixXcd a2(n, n);
      VectorXcd d2(n);
      for (int k = 0; k < n; ++k) {
        a2.col(k) = a.col(sigma[static_cast<std::size_t>(k)]);
        d2(k) = s->d(sigma[static_cast<std::size_t>(k)]);
      }
      loops.push_back({name + " paired", a2, d2, sigma});
    }
  }
  return loops;
}

TEST(ObjectivesLq, CostMatchesRk4Integration) {
  const auto loops = small_loops();
  ASSERT_GE(loops.size(), 6u);
  for (const double r : {1.0, 0.25}) {
    for (const auto& l : loops) {
      const MatrixXcd k = gain_matrix(l.a, l.d, l.pairing);
      const double integrated = rk4_lq_cost(k, r);
      EXPECT_NEAR(lq_cost(l.a, l.d, l.pairing, r), integrated, 1e-6 * integrated)
          << l.name << " r = " << r;
    }
  }
}

TEST(ObjectivesLq, CostMatchesAKroneckerSolveOfThePairedLoop) {
  for (const auto& l : small_loops()) {
    const MatrixXcd k = gain_matrix(l.a, l.d, l.pairing);
    const double expected = kronecker_lq_cost(k, 0.7);
    EXPECT_NEAR(lq_cost(l.a, l.d, l.pairing, 0.7), expected, 1e-9 * expected) << l.name;
    const double f = kronecker_surrogate(k);
    EXPECT_NEAR(transient_surrogate(l.a, l.d, l.pairing, 1.0), f, 1e-9 * std::abs(f)) << l.name;
  }
}

TEST(ObjectivesLq, UnstructuredOptimumAtKEqualsIdentityOverRootR) {
  for (const double r : {1.0, 4.0, 0.09}) {
    for (const Eigen::Index n : {2, 5}) {
      const MatrixXcd a = MatrixXcd::Identity(n, n);
      // K = I/√r: P = (1 + r/r)/(2/√r)·I = √r·I, so J = n√r.
      const VectorXcd d = VectorXcd::Constant(n, 1.0 / std::sqrt(r));
      EXPECT_NEAR(lq_cost(a, d, {}, r), static_cast<double>(n) * std::sqrt(r),
                  1e-12 * static_cast<double>(n));
    }
  }
}

TEST(ObjectivesLq, DescentOnADiagonalLoopReachesTheClosedFormOptimum) {
  // A = diag(a_i): J = Σ (1 + r a_i² d_i²)/(2 a_i d_i), minimal at d_i = 1/(a_i √r)
  // with J = n√r.
  std::mt19937_64 rng(3);
  const int n = 6;
  for (const double r : {1.0, 0.2}) {
    MatrixXcd a = MatrixXcd::Zero(n, n);
    VectorXcd d0(n);
    for (int i = 0; i < n; ++i) {
      a(i, i) = uniform(rng, 0.5, 3.0);
      d0(i) = uniform(rng, 0.05, 5.0);
    }
    objective_options options;
    options.effort_weight = r;
    const optimised_gain g = minimise_lq(a, d0, {}, options);
    EXPECT_NEAR(g.objective, n * std::sqrt(r), 1e-8 * n) << g.stopped_because;
    for (int i = 0; i < n; ++i) {
      EXPECT_NEAR(g.d(i).real(), 1.0 / (a(i, i).real() * std::sqrt(r)), 1e-4) << i;
      EXPECT_EQ(g.d(i).imag(), 0.0);
    }
  }
}

// Central differences of value along random complex directions δd against
// 2 Re Σ slope_j δd_j.
template <class Value, class Slope>
void expect_slope_matches_differences(const small_loop& l, Value value, Slope slope_of) {
  std::mt19937_64 rng(11);
  const objective_slope s = slope_of(l.a, l.d, l.pairing);
  ASSERT_EQ(s.slope.size(), l.d.size()) << l.name;
  const bool real = is_real(l.a) && is_real(l.d);
  for (int trial = 0; trial < 4; ++trial) {
    VectorXcd direction = random_cvector(rng, l.d.size());
    if (real && trial % 2 == 0) direction = direction.real().cast<cplx>().eval();
    direction = direction.cwiseProduct(l.d);  // relative perturbations
    const double h = 1e-5;
    const double difference = (value(l.a, VectorXcd(l.d + h * direction), l.pairing) -
                               value(l.a, VectorXcd(l.d - h * direction), l.pairing)) /
                              (2.0 * h);
    const double predicted = 2.0 * (s.slope.transpose() * direction)(0, 0).real();
    EXPECT_NEAR(predicted, difference, 1e-5 * (std::abs(difference) + s.value))
        << l.name << " trial " << trial;
  }
}

TEST(ObjectivesLq, SlopeMatchesCentralDifferences) {
  for (const auto& l : small_loops()) {
    for (const double r : {1.0, 3.0}) {
      expect_slope_matches_differences(
          l,
          [r](const MatrixXcd& a, const VectorXcd& d, const std::vector<int>& p) {
            return kronecker_lq_cost(gain_matrix(a, d, p), r);
          },
          [r](const MatrixXcd& a, const VectorXcd& d, const std::vector<int>& p) {
            return lq_cost_slope(a, d, p, r);
          });
    }
  }
}

// The slope of the decay rate min Re λ(K), which the rate-constrained
// descent uses, against central differences of Eigen's eigenvalues. The
// margin construction ties several real parts at the minimum, where min Re λ
// has a kink (so does a conjugate pair under a complex δd), so the loops
// here perturb its d by random factors until one eigenvalue alone is slowest.
TEST(ObjectivesLq, DecayRateSlopeMatchesCentralDifferences) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> factor(0.5, 1.5);
  int checked = 0;
  for (small_loop l : small_loops()) {
    bool found = false;
    for (int attempt = 0; attempt < 40 && !found; ++attempt) {
      VectorXcd d = l.d;
      for (Eigen::Index j = 0; j < d.size(); ++j) d(j) *= factor(rng);
      const VectorXcd lambda = reference_eigenvalues(gain_matrix(l.a, d, l.pairing));
      const double slowest = lambda.real().minCoeff();
      double next = std::numeric_limits<double>::infinity();
      for (const auto& z : lambda) {
        if (z.real() > slowest + 1e-12 * std::abs(slowest)) next = std::min(next, z.real());
      }
      const auto at_minimum =
          (lambda.real().array() <= slowest + 1e-12 * std::abs(slowest)).count();
      if (slowest > 0.0 && next - slowest > 0.05 * slowest && at_minimum == 1) {
        l.d = d;
        found = true;
      }
    }
    if (!found) continue;
    ++checked;
    expect_slope_matches_differences(
        l,
        [](const MatrixXcd& a, const VectorXcd& dd, const std::vector<int>& p) {
          return reference_eigenvalues(gain_matrix(a, dd, p)).real().minCoeff();
        },
        [](const MatrixXcd& a, const VectorXcd& dd, const std::vector<int>& p) {
          const detail::loop_value v = detail::lq_value(a, dd, p, 1.0, true);
          return objective_slope{v.decay_rate, v.decay_slope};
        });
  }
  EXPECT_GE(checked, 6);
}

TEST(ObjectivesTransient, SlopeMatchesCentralDifferences) {
  for (const auto& l : small_loops()) {
    expect_slope_matches_differences(
        l,
        [](const MatrixXcd& a, const VectorXcd& d, const std::vector<int>& p) {
          return kronecker_surrogate(gain_matrix(a, d, p));
        },
        [](const MatrixXcd& a, const VectorXcd& d, const std::vector<int>& p) {
          return transient_surrogate_slope(a, d, p, 1.0);
        });
  }
}

// Φ of objectives.hpp restated with Eigen's matrix exponential at every
// sample: τ_i = lo·2^{i/5} from lo = 10⁻²/max|λ(K̂)| to the first τ_i ≥ hi =
// 10²/min Re λ(K̂), stopping after the first ℓ_i < −30.
double sampled_peak_by_definition(const MatrixXcd& k) {
  const double s = k.trace().real() / static_cast<double>(k.rows());
  const MatrixXcd k_hat = k / s;
  const VectorXcd lambda = reference_eigenvalues(k_hat);
  const double lo = 1e-2 / lambda.cwiseAbs().maxCoeff();
  const double hi = 1e2 / lambda.real().minCoeff();
  std::vector<double> ell;
  for (int i = 0;; ++i) {
    const double tau = lo * std::pow(2.0, i / 5.0);
    const MatrixXcd e = MatrixXcd(-k_hat * tau).exp();
    const MatrixXcd gram = e.adjoint() * e;
    ell.push_back(std::log((gram * gram * gram * gram).trace().real()) / 8.0);
    if (ell.back() < -30.0 || tau >= hi) break;
  }
  double top = -inf;
  for (const double l : ell) top = std::max(top, l);
  double sum = 0.0;
  for (const double l : ell) sum += std::exp(16.0 * (l - top));
  return top + std::log(sum) / 16.0;
}

TEST(ObjectivesTransient, SampledPeakMatchesItsDefinition) {
  std::vector<small_loop> loops = small_loops();
  const transform jacobi = transform::jacobi(12);
  loops.push_back({"jacobi(12)", jacobi.inverse(), stabilizing_d(jacobi), {}});
  for (const auto& l : loops) {
    const double expected = sampled_peak_by_definition(gain_matrix(l.a, l.d, l.pairing));
    EXPECT_NEAR(sampled_peak(l.a, l.d, l.pairing), expected, 1e-9 * std::max(1.0, expected))
        << l.name;
  }
}

TEST(ObjectivesTransient, SampledPeakSlopeMatchesCentralDifferences) {
  for (const auto& l : small_loops()) {
    const VectorXcd grid = l.d;
    expect_slope_matches_differences(
        l,
        [&](const MatrixXcd& a, const VectorXcd& d, const std::vector<int>& p) {
          return sampled_peak(a, d, p, grid);
        },
        [&](const MatrixXcd& a, const VectorXcd& d, const std::vector<int>& p) {
          return sampled_peak_slope(a, d, p, grid);
        });
  }
}

TEST(ObjectivesLq, BestScalingMatchesABruteScanOverC) {
  for (const auto& l : small_loops()) {
    for (const double r : {1.0, 0.1}) {
      const MatrixXcd k = gain_matrix(l.a, l.d, l.pairing);
      // Log grid over c ∈ [1e-4, 1e4], then golden section on log c.
      double best_log = 0.0, best = inf;
      for (int i = 0; i <= 800; ++i) {
        const double lc = std::log(1e-4) + i * (std::log(1e8) / 800.0);
        const double v = kronecker_lq_cost(std::exp(lc) * k, r);
        if (v < best) best = v, best_log = lc;
      }
      double lo = best_log - std::log(1e8) / 800.0, hi = best_log + std::log(1e8) / 800.0;
      const double g = 0.5 * (std::sqrt(5.0) - 1.0);
      for (int it = 0; it < 80; ++it) {
        const double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo);
        if (kronecker_lq_cost(std::exp(x1) * k, r) < kronecker_lq_cost(std::exp(x2) * k, r)) {
          hi = x2;
        } else {
          lo = x1;
        }
      }
      const double c_scan = std::exp(0.5 * (lo + hi));
      const double cost_scan = kronecker_lq_cost(c_scan * k, r);
      const scaling s = best_scaling(l.a, l.d, l.pairing, r);
      EXPECT_NEAR(s.cost, cost_scan, 1e-9 * cost_scan) << l.name;
      EXPECT_NEAR(s.c, c_scan, 1e-4 * c_scan) << l.name;
      // With a rate above the optimum's, c is pushed up to meet it exactly.
      const double decay = reference_eigenvalues(k).real().minCoeff();
      const double rate = 2.0 * s.c * decay;
      const scaling sr = best_scaling(l.a, l.d, l.pairing, r, rate);
      EXPECT_NEAR(sr.c * decay, rate, 1e-9 * rate) << l.name;
      EXPECT_NEAR(sr.cost, kronecker_lq_cost(sr.c * k, r), 1e-9 * sr.cost) << l.name;
    }
  }
}

TEST(ObjectivesLq, UnstableLoopsCostInfinity) {
  MatrixXcd a = MatrixXcd::Identity(3, 3);
  VectorXcd d = VectorXcd::Ones(3);
  d(1) = -0.5;
  EXPECT_EQ(lq_cost(a, d), inf);
  EXPECT_EQ(transient_surrogate(a, d), inf);
  EXPECT_EQ(best_scaling(a, d).cost, inf);
  EXPECT_EQ(lq_cost_slope(a, d).value, inf);
  d(1) = 0.0;  // an eigenvalue at 0
  EXPECT_EQ(lq_cost(a, d), inf);
}

struct bar_case {
  std::string name;
  transform t;
  double factor;  // min_c J(c·d₀) / J(optimised) at least this
};

std::vector<bar_case> bar_cases() {
  // The paper's Φ: its margin D is the component search's (ρ 0.61, where the
  // greedy search's is 0.082), whose best scaling is already within 1.25 of
  // the descent's J (94.6 against 76.75); from the greedy search's D
  // (137.3) the descent reaches the same 76.75, 1.79 below it.
  return {{"jacobi(12)", transform::jacobi(12), 1.5},
          {"jacobi(20)", transform::jacobi(20), 1.5},
          {"paper_hexagon", transform::paper_hexagon(), 1.2}};
}

// The descent must beat the best scaling of its start by 1.5 (measured:
// 2.6 on jacobi(12), 2.58 on jacobi(20)) and by 1.2 on the paper's Φ (1.23).
TEST(ObjectivesLq, OptimisedCostIsClearlyBelowTheBestScaledStart) {
  for (const auto& c : bar_cases()) {
    const MatrixXcd& a = c.t.inverse();
    const VectorXcd d0 = stabilizing_d(c.t);
    const optimised_gain g = minimise_lq(a, d0);
    const double scaled_start = kronecker_best_scaled_cost(gain_matrix(a, d0, {}), 1.0);
    const double optimised = kronecker_lq_cost(gain_matrix(a, g.d, {}), 1.0);
    std::printf(
        "  lq %-14s J(d0) %.6g  min_c J(c d0) %.6g  J(opt) %.6g  ratio %.3f  "
        "(n sqrt r = %d)  %d iterations, %s\n",
        c.name.c_str(), kronecker_lq_cost(gain_matrix(a, d0, {}), 1.0), scaled_start, optimised,
        scaled_start / optimised, c.t.size(), g.iterations, g.stopped_because.c_str());
    EXPECT_LE(optimised * c.factor, scaled_start) << c.name;
    EXPECT_NEAR(g.objective, optimised, 1e-8 * optimised) << c.name;
    EXPECT_LE(g.objective, g.objective_scaled) << c.name;
    EXPECT_LE(g.objective_scaled, g.objective_start) << c.name;
    EXPECT_GE(optimised, c.t.size() * (1.0 - 1e-9)) << c.name << ": below the unstructured optimum";
  }
}

TEST(ObjectivesLq, RateConstraintHoldsAtEveryResult) {
  for (const auto& c : bar_cases()) {
    const MatrixXcd& a = c.t.inverse();
    const VectorXcd d0 = stabilizing_d(c.t);
    const optimised_gain free = minimise_lq(a, d0);
    const double free_rate = reference_eigenvalues(gain_matrix(a, free.d, {})).real().minCoeff();
    objective_options options;
    options.rate = 3.0 * free_rate;  // the unconstrained optimum is too slow for it
    const optimised_gain g = minimise_lq(a, d0, {}, options);
    const double rate = reference_eigenvalues(gain_matrix(a, g.d, {})).real().minCoeff();
    EXPECT_GE(rate, *options.rate * (1.0 - 1e-9)) << c.name;
    const double scaled = best_scaling(a, d0, {}, 1.0, options.rate).cost;
    EXPECT_NEAR(g.objective_scaled, scaled, 1e-9 * scaled) << c.name;
    EXPECT_LT(g.objective, scaled) << c.name;
    EXPECT_GE(g.objective, free.objective * (1.0 - 1e-9)) << c.name << ": a constraint cannot help";
    std::printf("  lq %-14s rate %.4g: min_c J %.6g  J(opt) %.6g (unconstrained %.6g)\n",
                c.name.c_str(), *options.rate, scaled, g.objective, free.objective);
  }
}

TEST(ObjectivesLq, NoIterationsReturnsTheBestScaling) {
  const transform t = transform::jacobi(6);
  const VectorXcd d0 = stabilizing_d(t);
  objective_options options;
  options.max_iterations = 0;
  const optimised_gain g = minimise_lq(t.inverse(), d0, {}, options);
  const scaling s = best_scaling(t.inverse(), d0);
  EXPECT_EQ(g.iterations, 0);
  EXPECT_EQ(g.stopped_because, "iteration cap");
  EXPECT_NEAR((g.d - s.c * d0).norm(), 0.0, 1e-12 * d0.norm() * s.c);
  EXPECT_LE(g.objective, g.objective_start);
}

TEST(ObjectivesLq, ComplexLoopsImproveWithPhasesFree) {
  std::mt19937_64 rng(99);
  int tried = 0;
  for (int n : {4, 7}) {
    const MatrixXcd a = random_cmatrix(rng, n, n);
    const auto result = stabilize_single(a);
    const auto* s = std::get_if<single_stabilizer>(&result);
    if (s == nullptr) continue;
    ++tried;
    std::vector<int> sigma(static_cast<std::size_t>(n));
    for (int k = 0; k < n; ++k) sigma[static_cast<std::size_t>(k)] = n - 1 - k;
    // With the reversed pairing d₀ need not stabilize; use the identity then.
    const bool paired = std::isfinite(lq_cost(a, s->d, sigma));
    const std::vector<int> pairing = paired ? sigma : std::vector<int>{};
    const optimised_gain g = minimise_lq(a, s->d, pairing);
    const double expected = kronecker_lq_cost(gain_matrix(a, g.d, pairing), 1.0);
    EXPECT_NEAR(g.objective, expected, 1e-8 * expected);
    EXPECT_LT(g.objective, g.objective_scaled);
    EXPECT_GE(g.objective, n * (1.0 - 1e-9));
  }
  EXPECT_GE(tried, 1);
}

// Without the chain start the descent stays in the margin construction's
// basin: on jacobi(20) it stops at a stationary point 1.36 below the best
// scaling. The chain start finds a lower minimum there and is never worse.
TEST(ObjectivesLq, TheChainStartFindsALowerMinimumThanTheConstructionAlone) {
  for (const auto& c : bar_cases()) {
    const MatrixXcd& a = c.t.inverse();
    const VectorXcd d0 = stabilizing_d(c.t);
    objective_options alone;
    alone.chain_start = false;
    const optimised_gain one = minimise_lq(a, d0, {}, alone);
    const optimised_gain both = minimise_lq(a, d0);
    EXPECT_FALSE(one.chain.has_value()) << c.name;
    ASSERT_TRUE(both.chain.has_value()) << c.name;
    const double j_one = kronecker_lq_cost(gain_matrix(a, one.d, {}), 1.0);
    const double j_both = kronecker_lq_cost(gain_matrix(a, both.d, {}), 1.0);
    std::printf("  lq %-14s from d0 alone %.6g, with the chain start %.6g (chain %.6g, %s)\n",
                c.name.c_str(), j_one, j_both, both.chain->objective,
                both.chain->chosen ? "chosen" : "not chosen");
    EXPECT_LE(j_both, j_one * (1.0 + 1e-9)) << c.name;
    EXPECT_EQ(both.chain->chosen, both.chain->objective < one.objective) << c.name;
    EXPECT_LE(both.chain->objective, both.chain->objective_scaled) << c.name;
    if (c.name == "jacobi(20)") {
      EXPECT_LT(j_both * 1.4, j_one) << "the second basin";
    }
  }
}

// The chain start stabilizes every leading block along its ordering, checked
// with Eigen's eigensolver on random real and complex matrices.
TEST(ChainStart, StabilizesEveryLeadingBlockAlongTheNestedOrdering) {
  std::mt19937_64 rng(2026);
  int found = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const int n = 2 + trial % 9;
    const MatrixXcd m = trial % 2 == 0 ? MatrixXcd(random_cmatrix(rng, n, n).real().cast<complex>())
                                       : random_cmatrix(rng, n, n);
    const auto d = detail::chain_start(m, {});
    const auto nested = nested_ordering(m);
    ASSERT_TRUE(nested.has_value()) << "a random matrix has a nested ordering";
    if (!d) continue;  // a step below 1e-12: allowed, but rare
    ++found;
    for (int k = 1; k <= n; ++k) {
      MatrixXcd block(k, k);
      for (int i = 0; i < k; ++i) {
        for (int j = 0; j < k; ++j) {
          const int row = nested->ordering[static_cast<std::size_t>(i)];
          block(i, j) = (*d)(row)*m(row, nested->ordering[static_cast<std::size_t>(j)]);
        }
      }
      const VectorXcd lambda = Eigen::ComplexEigenSolver<MatrixXcd>(block).eigenvalues();
      EXPECT_GT(lambda.real().minCoeff(), 0.0) << "trial " << trial << ", block " << k;
    }
    if (trial % 2 == 0) {
      EXPECT_EQ(d->imag().cwiseAbs().maxCoeff(), 0.0) << "real M, real d";
    }
    // The largest admissible steps: the first gain is a unit step.
    EXPECT_NEAR(std::abs((*d)(nested->ordering.front())), 1.0, 1e-15);
  }
  EXPECT_GE(found, 35);
}

// A zero diagonal leaves no first pivot: no nested ordering, no chain start.
TEST(ChainStart, NoNestedOrderingMeansNoChainStart) {
  const MatrixXcd swap = (MatrixXcd(2, 2) << 0.0, 1.0, 1.0, 0.0).finished();
  EXPECT_FALSE(nested_ordering(swap).has_value());
  EXPECT_FALSE(detail::chain_start(swap, {}).has_value());
}

TEST(ObjectivesTransient, PeakOfADenseSweepIsLowerAfterOptimisation) {
  for (const auto& c : bar_cases()) {
    const MatrixXcd& a = c.t.inverse();
    const VectorXcd d0 = stabilizing_d(c.t);
    const optimised_gain g = minimise_transient(a, d0);
    const MatrixXcd k0 = gain_matrix(a, d0, {});
    const MatrixXcd k1 = gain_matrix(a, g.d, {});
    const double before = swept_peak(k0, 1500);
    const double after = swept_peak(k1, 1500);
    std::printf(
        "  transient %-14s swept peak before %.6g  after %.6g  ratio %.3f  "
        "e^phi before %.6g after %.6g  %d iterations, %s\n",
        c.name.c_str(), before, after, before / after, std::exp(g.objective_start),
        std::exp(g.objective), g.iterations, g.stopped_because.c_str());
    EXPECT_LT(after, before) << c.name;
    EXPECT_LE(g.objective, g.objective_start) << c.name;
    // Scaled back to the start's decay rate.
    const double rate0 = reference_eigenvalues(k0).real().minCoeff();
    const double rate1 = reference_eigenvalues(k1).real().minCoeff();
    EXPECT_NEAR(rate1, rate0, 1e-8 * rate0) << c.name;
  }
}

TEST(ObjectivesTransient, SurrogateIsScaleFreeAndRateIsMetByScaling) {
  const transform t = transform::jacobi(8);
  const VectorXcd d0 = stabilizing_d(t);
  const MatrixXcd k0 = gain_matrix(t.inverse(), d0, {});
  EXPECT_NEAR(kronecker_surrogate(3.7 * k0), kronecker_surrogate(k0), 1e-9);
  objective_options options;
  options.rate = 2.5;
  const optimised_gain g = minimise_transient(t.inverse(), d0, {}, options);
  const double rate = reference_eigenvalues(gain_matrix(t.inverse(), g.d, {})).real().minCoeff();
  EXPECT_GE(rate, 2.5 * (1.0 - 1e-10));
  EXPECT_NEAR(rate, 2.5, 1e-8);
  EXPECT_LT(g.objective, g.objective_start);
}

TEST(Objectives, PreconditionsAreChecked) {
  const transform t = transform::jacobi(4);
  const MatrixXcd a = t.inverse();
  const VectorXcd d = stabilizing_d(t);
  EXPECT_EQ(catch_precondition([&] { (void)lq_cost(MatrixXcd::Ones(3, 2), d); }).field, "inverse");
  EXPECT_EQ(catch_precondition([&] { (void)lq_cost(a, VectorXcd::Ones(3)); }).field, "d");
  VectorXcd bad = d;
  bad(2) = complex(std::nan(""), 0.0);
  EXPECT_EQ(catch_precondition([&] { (void)minimise_lq(a, bad); }).field, "d/2");
  MatrixXcd bad_a = a;
  bad_a(1, 1) = inf;
  EXPECT_EQ(catch_precondition([&] { (void)minimise_transient(bad_a, d); }).field, "inverse/1/1");
  EXPECT_EQ(catch_precondition([&] { (void)lq_cost(a, d, {}, 0.0); }).field, "effort_weight");
  EXPECT_EQ(catch_precondition([&] { (void)best_scaling(a, d, {}, -1.0); }).field, "effort_weight");
  EXPECT_EQ(catch_precondition([&] { (void)best_scaling(a, d, {}, 1.0, 0.0); }).field, "rate");
  objective_options options;
  options.rate = -1.0;
  EXPECT_EQ(catch_precondition([&] { (void)minimise_lq(a, d, {}, options); }).field, "rate");
  options.rate = std::nan("");
  EXPECT_EQ(catch_precondition([&] { (void)minimise_transient(a, d, {}, options); }).field, "rate");
  options = {};
  options.effort_weight = inf;
  EXPECT_EQ(catch_precondition([&] { (void)minimise_lq(a, d, {}, options); }).field,
            "effort_weight");
  options = {};
  options.max_iterations = -1;
  EXPECT_EQ(catch_precondition([&] { (void)minimise_lq(a, d, {}, options); }).field,
            "max_iterations");
  EXPECT_EQ(catch_precondition([&] { (void)lq_cost(a, d, {0, 1, 2}); }).field, "pairing");
  EXPECT_EQ(catch_precondition([&] { (void)lq_cost(a, d, {0, 1, 1, 3}); }).field, "pairing/2");
  EXPECT_EQ(catch_precondition([&] { (void)lq_cost(a, d, {0, 1, 4, 2}); }).field, "pairing/2");
  const VectorXcd unstable = -d;
  EXPECT_EQ(catch_precondition([&] { (void)minimise_lq(a, unstable); }).field, "d");
  EXPECT_EQ(catch_precondition([&] { (void)minimise_transient(a, unstable); }).field, "d");
}

TEST(Objectives, InterruptStopsTheDescent) {
  const transform t = transform::jacobi(10);
  const VectorXcd d = stabilizing_d(t);
  int asked = 0;
  objective_options options;
  options.stop = interrupt([&] { return ++asked > 3; });
  EXPECT_THROW((void)minimise_lq(t.inverse(), d, {}, options), interrupted);
  asked = 0;
  EXPECT_THROW((void)minimise_transient(t.inverse(), d, {}, options), interrupted);
}

// The descent with the gradient deferred to the accepted trial takes the
// same steps to the same point as with a gradient at every trial, on the
// Rosenbrock function in 4 variables (its curved valley makes the line
// search halve), and asks for fewer gradients.
TEST(ObjectivesDescent, DeferringTheGradientLeavesTheStepsUnchanged) {
  auto run = [](bool defer, int& gradients) {
    gradients = 0;
    const formation::core::detail::objective_function f = [&](rvector& x, bool with_gradient) {
      double value = 0.0;
      rvector g = rvector::Zero(x.size());
      for (Eigen::Index i = 0; i + 1 < x.size(); ++i) {
        const double a = x(i + 1) - x(i) * x(i);
        const double b = 1.0 - x(i);
        value += 100.0 * a * a + b * b;
        g(i) += -400.0 * x(i) * a - 2.0 * b;
        g(i + 1) += 200.0 * a;
      }
      if (!with_gradient) return formation::core::detail::evaluation{value, rvector()};
      ++gradients;
      return formation::core::detail::evaluation{value, g};
    };
    rvector x0(4);
    x0 << -1.2, 1.0, -1.2, 1.0;
    rvector x = x0;
    formation::core::detail::evaluation start = f(x, true);
    return formation::core::detail::minimise_bfgs(f, x0, start, 200, interrupt(), defer);
  };
  int every = 0;
  int deferred = 0;
  const auto a = run(false, every);
  const auto b = run(true, deferred);
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_EQ(a.value, b.value);
  EXPECT_TRUE((a.x.array() == b.x.array()).all()) << a.x.transpose() << "\n" << b.x.transpose();
  EXPECT_LT(a.value, 1e-10) << a.stopped_because;
  EXPECT_LT(deferred, every);
}

}  // namespace
