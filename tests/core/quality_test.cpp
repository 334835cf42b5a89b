// The quality report (quality.hpp): every figure against an independent
// computation in this file: a dense sweep of the matrix exponential
// (Eigen's MatrixFunctions), RK4 integration of the LQ cost, a brute
// frequency grid of σ_min, simulations of the delayed and of the sampled
// loop, and closed forms derived by hand for normal loops.
#include "formation/core/quality.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <unsupported/Eigen/MatrixFunctions>
#include <variant>
#include <vector>

#include "formation/core/double_integrator.hpp"
#include "formation/core/error.hpp"
#include "formation/core/interrupt.hpp"
#include "formation/core/stabilizer.hpp"
#include "formation/core/transform.hpp"
#include "support/test_support.hpp"

namespace {

using namespace formation::core;
using namespace formation::test;
using Eigen::MatrixXcd;
using Eigen::VectorXcd;

constexpr double inf = std::numeric_limits<double>::infinity();

struct single_loop {
  std::string name;
  MatrixXcd a;
  VectorXcd d;
};

struct double_loop {
  std::string name;
  MatrixXcd a;
  VectorXcd d1, d2;
  bool proportional = true;
};

MatrixXcd random_real(std::mt19937_64& rng, int n) {
  return MatrixXcd(random_cmatrix(rng, n, n).real().cast<cplx>());
}

// Stable loops: stabilizers of random transforms (real and complex) and of
// Jacobi transforms.
std::vector<single_loop> single_loops() {
  std::mt19937_64 rng(20240611);
  std::vector<single_loop> loops;
  for (int n : {3, 5, 8, 12}) {
    for (bool complex_entries : {false, true}) {
      const MatrixXcd a = complex_entries ? random_cmatrix(rng, n, n) : random_real(rng, n);
      const auto result = stabilize_single(a);
      if (const auto* s = std::get_if<single_stabilizer>(&result)) {
        loops.push_back(
            {"random n=" + std::to_string(n) + (complex_entries ? " complex" : " real"), a, s->d});
      }
    }
  }
  for (int n : {4, 7}) {
    const transform t = transform::jacobi(n);
    const auto result = stabilize_single(t);
    if (const auto* s = std::get_if<single_stabilizer>(&result)) {
      loops.push_back({"jacobi n=" + std::to_string(n), t.inverse(), s->d});
    }
  }
  return loops;
}

MatrixXcd double_matrix(const MatrixXcd& a, const VectorXcd& d1, const VectorXcd& d2) {
  const Eigen::Index n = a.rows();
  MatrixXcd m = MatrixXcd::Zero(2 * n, 2 * n);
  m.topRightCorner(n, n) = MatrixXcd::Identity(n, n);
  m.bottomLeftCorner(n, n) = -a * d1.asDiagonal();
  m.bottomRightCorner(n, n) = -a * d2.asDiagonal();
  return m;
}

std::vector<double_loop> double_loops() {
  std::mt19937_64 rng(77);
  std::vector<double_loop> loops;
  for (int n : {3, 6}) {
    for (bool complex_entries : {false, true}) {
      const MatrixXcd a = complex_entries ? random_cmatrix(rng, n, n) : random_real(rng, n);
      const auto result = stabilize_double(transform::from_matrix(a.inverse()));
      if (const auto* s = std::get_if<double_stabilizer>(&result)) {
        loops.push_back({"random n=" + std::to_string(n) + (complex_entries ? " complex" : " real"),
                         a, s->d1.d, s->d2, true});
        // The same D₁ with D₂ perturbed entry by entry: not proportional.
        VectorXcd d2 = s->d2;
        for (Eigen::Index i = 0; i < d2.size(); ++i) d2(i) *= 1.0 + 0.2 * uniform(rng, -1.0, 1.0);
        const VectorXcd lambda = reference_eigenvalues(double_matrix(a, s->d1.d, d2));
        if (lambda.real().maxCoeff() < 0.0) {
          loops.push_back({loops.back().name + " perturbed", a, s->d1.d, d2, false});
        }
      }
    }
  }
  const transform t = transform::jacobi(5);
  const auto result = stabilize_double(t);
  if (const auto* s = std::get_if<double_stabilizer>(&result)) {
    loops.push_back({"jacobi n=5", t.inverse(), s->d1.d, s->d2, true});
  }
  return loops;
}

double norm2(const MatrixXcd& m) { return Eigen::JacobiSVD<MatrixXcd>(m).singularValues()(0); }
double sigma_min(const MatrixXcd& m) {
  const Eigen::VectorXd s = Eigen::JacobiSVD<MatrixXcd>(m).singularValues();
  return s(s.size() - 1);
}
double decay_of(const MatrixXcd& f) { return -reference_eigenvalues(f).real().maxCoeff(); }

// max_t ‖e^{Ft}‖₂ on a grid of `points` over [0, horizon], then refined by a
// golden-section search around the best grid point.
double swept_peak(const MatrixXcd& f, double horizon, int points) {
  auto value = [&](double t) { return norm2(MatrixXcd(f * t).exp()); };
  const double dt = horizon / points;
  int best = 0;
  double best_value = 1.0;
  for (int i = 1; i <= points; ++i) {
    const double v = value(i * dt);
    if (v > best_value) best_value = v, best = i;
  }
  if (best == 0) return best_value;
  double lo = (best - 1) * dt, hi = (best + 1) * dt;
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  for (int k = 0; k < 60; ++k) {
    const double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo);
    (value(x1) > value(x2) ? hi : lo) = value(x1) > value(x2) ? x2 : x1;
  }
  return std::max(best_value, value(0.5 * (lo + hi)));
}

void expect_peak(const MatrixXcd& f, const transient_peak& p, const std::string& name) {
  const double horizon = 40.0 / decay_of(f);
  const double swept = swept_peak(f, horizon, 1500);
  EXPECT_GE(p.lower, 1.0) << name;
  EXPECT_LE(p.upper, 1.01 * p.lower) << name;
  EXPECT_LE(swept, p.upper * (1.0 + 1e-9)) << name;
  EXPECT_GE(swept, p.lower * (1.0 - 1e-6)) << name << ": the sweep finds a lower peak";
  EXPECT_NEAR(norm2(MatrixXcd(f * p.time).exp()), p.lower, 1e-8 * p.lower) << name;
  // The a-priori bound dominates the sweep at every point.
  for (int i = 0; i <= 50; ++i) {
    const double t = horizon * i / 50.0;
    EXPECT_LE(norm2(MatrixXcd(f * t).exp()), p.bound * std::exp(-p.bound_rate * t) * (1 + 1e-9))
        << name << " at t = " << t;
  }
}

// Σ over the columns x₀ of x0s of ∫ ‖P_e x‖² + r‖G x‖² dt along ẋ = F x,
// by RK4 on the state and the running cost together, until the state is
// negligible. P_e keeps the first `rows` coordinates (the error e).
double rk4_cost(const MatrixXcd& f, const MatrixXcd& gain, Eigen::Index rows, double r,
                const MatrixXcd& x0s) {
  const double fastest = reference_eigenvalues(f).cwiseAbs().maxCoeff();
  const double dt = 0.05 / std::max(fastest, norm2(f) * 0.25);
  auto integrand = [&](const MatrixXcd& x) {
    return x.topRows(rows).squaredNorm() + r * (gain * x).squaredNorm();
  };
  MatrixXcd x = x0s;
  double cost = 0.0;
  const double horizon = 80.0 / decay_of(f);
  for (double t = 0.0; t < horizon && x.squaredNorm() > 1e-18 * static_cast<double>(x0s.cols());
       t += dt) {
    const MatrixXcd k1 = f * x;
    const MatrixXcd x2 = x + 0.5 * dt * k1;
    const MatrixXcd k2 = f * x2;
    const MatrixXcd x3 = x + 0.5 * dt * k2;
    const MatrixXcd k3 = f * x3;
    const MatrixXcd x4 = x + dt * k3;
    const MatrixXcd k4 = f * x4;
    cost += dt / 6.0 * (integrand(x) + 2.0 * integrand(x2) + 2.0 * integrand(x3) + integrand(x4));
    x += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
  return cost;
}

// min_ω σ_min(iωI − F) on a grid over |ω| ≤ ‖F‖ + decay (beyond, σ_min ≥ |ω| − ‖F‖
// exceeds the value at the slowest eigenvalue's frequency), refined around the
// best grid points by golden section.
double brute_radius(const MatrixXcd& f) {
  const Eigen::Index n = f.rows();
  auto value = [&](double w) {
    return sigma_min(MatrixXcd(cplx(0.0, w) * MatrixXcd::Identity(n, n) - f));
  };
  const double w_max = norm2(f) + decay_of(f);
  const std::size_t points = 3000;
  const double step = 2.0 * w_max / static_cast<double>(points);
  auto omega = [&](std::size_t i) { return -w_max + step * static_cast<double>(i); };
  std::vector<double> values(points + 1);
  for (std::size_t i = 0; i <= points; ++i) values[i] = value(omega(i));
  double best = *std::min_element(values.begin(), values.end());
  for (std::size_t i = 1; i < points; ++i) {
    // Refine each local minimum of the grid that comes near the best.
    if (values[i] > 1.5 * best || values[i] > values[i - 1] || values[i] > values[i + 1]) continue;
    double lo = omega(i - 1), hi = omega(i + 1);
    const double g = 0.5 * (std::sqrt(5.0) - 1.0);
    for (int k = 0; k < 50; ++k) {
      const double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo);
      if (value(x1) < value(x2))
        hi = x2;
      else
        lo = x1;
    }
    best = std::min(best, value(0.5 * (lo + hi)));
  }
  return best;
}

// log‖x‖ at the end of the run minus its maximum over the middle tenth:
// below 0 when the run decays, above 0 when it grows.
double tail_growth(const std::vector<double>& log_norms) {
  const std::size_t n = log_norms.size();
  const auto at = [&](std::size_t i) { return log_norms.begin() + static_cast<long>(i); };
  const double middle = *std::max_element(at(n * 4 / 10), at(n / 2));
  const double end = *std::max_element(at(n * 9 / 10), log_norms.end());
  return end - middle;
}

// ẋ = F₀ x(t) + F₁ x(t − τ), constant history x₀, by RK4 with step τ/steps
// (at most 0.1/‖[F₀ F₁]‖); the delayed values at half steps are the mean of
// the neighbouring stored points. Returns log‖x‖ after each step (the state
// and its history are rescaled together, which a linear system allows).
std::vector<double> simulate_delay(const MatrixXcd& f0, const MatrixXcd& f1, double tau,
                                   const VectorXcd& x0, double horizon) {
  const double speed = norm2(f0) + norm2(f1);
  const auto steps = static_cast<std::size_t>(std::max(20.0, std::ceil(tau * speed / 0.1)));
  const double dt = tau / static_cast<double>(steps);
  // A ring of the last steps + 1 states: x(t − τ) is at `oldest`.
  std::vector<VectorXcd> history(steps + 1, x0);
  std::size_t oldest = 0;
  VectorXcd x = x0, dh(x0.size());
  double log_scale = 0.0;
  std::vector<double> log_norms;
  for (double t = 0.0; t < horizon; t += dt) {
    const VectorXcd& d0 = history[oldest];
    const VectorXcd& d1 = history[(oldest + 1) % history.size()];
    dh = 0.5 * (d0 + d1);
    const VectorXcd k1 = f0 * x + f1 * d0;
    const VectorXcd k2 = f0 * (x + 0.5 * dt * k1) + f1 * dh;
    const VectorXcd k3 = f0 * (x + 0.5 * dt * k2) + f1 * dh;
    const VectorXcd k4 = f0 * (x + dt * k3) + f1 * d1;
    x += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    history[oldest] = x;  // the newest now
    oldest = (oldest + 1) % history.size();
    const double norm = x.norm();
    log_norms.push_back(log_scale + std::log(norm));
    if (norm > 1e100 || norm < 1e-100) {
      for (auto& h : history) h /= norm;
      x /= norm;
      log_scale += std::log(norm);
    }
  }
  return log_norms;
}

// log‖x_k‖ along x_{k+1} = S x_k, rescaled as it goes.
std::vector<double> iterate(const MatrixXcd& step, const VectorXcd& x0, int count) {
  VectorXcd x = x0;
  double log_scale = 0.0;
  std::vector<double> log_norms;
  for (int k = 0; k < count; ++k) {
    x = step * x;
    const double norm = x.norm();
    log_norms.push_back(log_scale + std::log(norm));
    x /= norm;
    log_scale += std::log(norm);
  }
  return log_norms;
}

TEST(QualitySingle, TransientPeakBracketsADenseSweep) {
  const auto loops = single_loops();
  ASSERT_GE(loops.size(), 7u);
  for (const auto& l : loops) {
    const quality_report q = assess_single(l.a, l.d);
    expect_peak(MatrixXcd(-l.a * l.d.asDiagonal()), q.peak, l.name);
  }
}

// A loop far from normal, where ‖e^{Ft}‖ has many singular values of the
// size of the largest near the peak: the paper's chain order at n = 40
// with the given pairing. The sweep steps E_k = E_{k−1}e^{F dt} with one
// exponential of Eigen's and takes each norm as √λ_max(EᴴE) by a dense
// eigen-solve, then refines around the best grid point by golden section.
TEST(QualitySingle, TransientPeakOfAFarFromNormalLoopBracketsASweep) {
  const transform t = transform::jacobi(40);
  const auto result = stabilize_single(t);
  const auto* s = std::get_if<single_stabilizer>(&result);
  ASSERT_NE(s, nullptr);
  const MatrixXcd f = -t.inverse() * s->d.asDiagonal();
  const transient_peak p = assess_single(t.inverse(), s->d).peak;
  ASSERT_GT(p.lower, 20.0) << "the loop is meant to be far from normal";
  EXPECT_LE(p.upper, 1.01 * p.lower);
  EXPECT_NEAR(norm2(MatrixXcd(f * p.time).exp()), p.lower, 1e-8 * p.lower);

  auto gram_norm = [](const MatrixXcd& m) {
    const MatrixXcd gram = m.adjoint() * m;
    return std::sqrt(Eigen::SelfAdjointEigenSolver<MatrixXcd>(gram).eigenvalues().maxCoeff());
  };
  const double horizon = 30.0 / decay_of(f);
  const int points = 400;
  const double dt = horizon / points;
  const MatrixXcd step = MatrixXcd(f * dt).exp();
  MatrixXcd e = MatrixXcd::Identity(f.rows(), f.cols());
  double grid_best = 1.0;
  int best = 0;
  for (int i = 1; i <= points; ++i) {
    e = (e * step).eval();
    const double v = gram_norm(e);
    EXPECT_LE(v, p.upper * (1.0 + 1e-9)) << "at t = " << i * dt;
    if (v > grid_best) grid_best = v, best = i;
  }
  auto value = [&](double time) { return gram_norm(MatrixXcd(f * time).exp()); };
  double lo = (best - 1) * dt, hi = (best + 1) * dt;
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  for (int k = 0; k < 40; ++k) {
    const double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo);
    if (value(x1) > value(x2)) {
      hi = x2;
    } else {
      lo = x1;
    }
  }
  const double swept = std::max(grid_best, value(0.5 * (lo + hi)));
  EXPECT_LE(swept, p.upper * (1.0 + 1e-9));
  EXPECT_GE(swept, p.lower * (1.0 - 1e-6)) << "the sweep finds a lower peak";
}

TEST(QualitySingle, LqCostMatchesRk4Integration) {
  const auto loops = single_loops();
  for (const double r : {1.0, 0.3}) {
    for (std::size_t i = 0; i < (r == 1.0 ? loops.size() : 3); ++i) {
      const auto& l = loops[i];
      const MatrixXcd k = l.a * l.d.asDiagonal();
      const Eigen::Index n = k.rows();
      quality_options options;
      options.effort_weight = r;
      const quality_report q = assess_single(l.a, l.d, options);
      const double integrated = rk4_cost(-k, -k, n, r, MatrixXcd::Identity(n, n));
      EXPECT_NEAR(q.lq_cost, integrated, 1e-6 * integrated) << l.name << " r = " << r;
      EXPECT_NEAR(q.lq_optimum, static_cast<double>(n) * std::sqrt(r), 1e-12);
      EXPECT_NEAR(q.lq_ratio, q.lq_cost / q.lq_optimum, 1e-12 * q.lq_ratio);
      EXPECT_GE(q.lq_ratio, 1.0 - 1e-9) << l.name;
    }
  }
}

TEST(QualitySingle, StabilityRadiusMatchesABruteFrequencyGrid) {
  for (const auto& l : single_loops()) {
    const MatrixXcd k = l.a * l.d.asDiagonal();
    const quality_report q = assess_single(l.a, l.d);
    const double brute = brute_radius(-k);
    EXPECT_LE(q.stability_radius, brute * (1.0 + 1e-4)) << l.name;
    EXPECT_GE(q.stability_radius, brute * (1.0 - 1e-4)) << l.name;
    EXPECT_NEAR(q.relative_stability_radius, q.stability_radius / norm2(k),
                1e-12 * q.stability_radius)
        << l.name;
    EXPECT_LE(q.stability_radius, q.decay_rate * (1.0 + 1e-12)) << l.name;
  }
}

TEST(QualitySingle, DelayMarginSeparatesDecayFromGrowth) {
  std::mt19937_64 rng(5);
  for (const auto& l : single_loops()) {
    const MatrixXcd k = l.a * l.d.asDiagonal();
    const Eigen::Index n = k.rows();
    const quality_report q = assess_single(l.a, l.d);
    ASSERT_TRUE(q.delay_margin.has_value()) << l.name;
    const double tau = *q.delay_margin;
    // The mode that crosses first, its eigenvector x_c (Eigen's solver) and
    // its phase distance φ = ωτ to the crossing: near τ the root moves by
    // Re ds/dτ = ω²/(1 + φ²), so the run must last ~(1 + φ²)/(ωφ) to show it.
    const Eigen::ComplexEigenSolver<MatrixXcd> eigen(k);
    Eigen::Index c = 0;
    (eigen.eigenvalues().array().arg().abs() * -1.0 + 0.5 * std::numbers::pi)
        .cwiseQuotient(eigen.eigenvalues().array().abs())
        .minCoeff(&c);
    const double omega = std::abs(eigen.eigenvalues()(c)), phi = omega * tau;
    const double horizon = std::max(400.0 * tau, 120.0 * (1.0 + phi * phi) / (omega * phi));
    const MatrixXcd zero = MatrixXcd::Zero(n, n);
    const VectorXcd x0 = random_cvector(rng, n), critical = eigen.eigenvectors().col(c);
    EXPECT_LT(tail_growth(simulate_delay(zero, -k, 0.95 * tau, x0, horizon)), 0.0) << l.name;
    EXPECT_LT(tail_growth(simulate_delay(zero, -k, 0.95 * tau, critical, horizon)), 0.0) << l.name;
    EXPECT_GT(tail_growth(simulate_delay(zero, -k, 1.05 * tau, critical, horizon)), 0.0) << l.name;
  }
}

TEST(QualitySingle, SamplingLimitSeparatesDecayFromGrowth) {
  std::mt19937_64 rng(6);
  for (const auto& l : single_loops()) {
    const MatrixXcd k = l.a * l.d.asDiagonal();
    const Eigen::Index n = k.rows();
    const quality_report q = assess_single(l.a, l.d);
    ASSERT_TRUE(q.sampling_limit.has_value()) << l.name;
    const double h = *q.sampling_limit;
    const VectorXcd x0 = random_cvector(rng, n);
    const MatrixXcd id = MatrixXcd::Identity(n, n);
    EXPECT_LT(tail_growth(iterate(id - 0.95 * h * k, x0, 40000)), 0.0) << l.name;
    EXPECT_GT(tail_growth(iterate(id - 1.05 * h * k, x0, 40000)), 0.0) << l.name;
  }
}

TEST(QualitySingle, DecayRatesAndGains) {
  for (const auto& l : single_loops()) {
    const MatrixXcd k = l.a * l.d.asDiagonal();
    const quality_report q = assess_single(l.a, l.d);
    const double decay = reference_eigenvalues(k).real().minCoeff();
    EXPECT_NEAR(q.decay_rate, decay, 1e-9 * std::abs(decay) + 1e-12) << l.name;
    EXPECT_LE(q.certified_decay_rate, q.decay_rate) << l.name;
    EXPECT_GE(q.certified_decay_rate, 0.9 * q.decay_rate) << l.name;
    EXPECT_NEAR(q.gain_norm, norm2(k), 1e-12 * norm2(k)) << l.name;
    const Eigen::VectorXd m = l.d.cwiseAbs();
    EXPECT_NEAR(q.gain_spread, m.maxCoeff() / m.minCoeff(), 1e-12 * q.gain_spread) << l.name;
  }
}

TEST(QualitySingle, NormalLoopHasTheClosedForms) {
  // Φ⁻¹ = I, D = diag(k): K = diag(k). ‖e^{−Kt}‖ = e^{−min k·t}: peak 1 at 0;
  // J = Σ ∫ e^{−2kt}(1 + r k²) dt = Σ (1 + r k²)/(2k); σ_min(iωI + K) =
  // min |iω + k_i|, least at ω = 0: min k; τ = π/(2 max k); h = 2/max k.
  const Eigen::VectorXd k = (Eigen::VectorXd(4) << 0.5, 1.0, 2.0, 3.0).finished();
  const double r = 0.7;
  quality_options options;
  options.effort_weight = r;
  const quality_report q =
      assess_single(MatrixXcd::Identity(4, 4), VectorXcd(k.cast<cplx>()), options);
  EXPECT_EQ(q.peak.lower, 1.0);
  EXPECT_EQ(q.peak.upper, 1.0);
  EXPECT_EQ(q.peak.time, 0.0);
  double j = 0.0;
  for (const double ki : k) j += (1.0 + r * ki * ki) / (2.0 * ki);
  EXPECT_NEAR(q.lq_cost, j, 1e-12 * j);
  EXPECT_NEAR(q.stability_radius, 0.5, 1e-4 * 0.5);
  EXPECT_NEAR(q.relative_stability_radius, 0.5 / 3.0, 1e-4);
  EXPECT_NEAR(*q.delay_margin, std::numbers::pi / 6.0, 1e-14);
  EXPECT_NEAR(*q.sampling_limit, 2.0 / 3.0, 1e-14);
  EXPECT_NEAR(q.decay_rate, 0.5, 1e-14);
  EXPECT_LE(q.certified_decay_rate, 0.5);
  EXPECT_GE(q.certified_decay_rate, 0.999 * 0.5 - 1e-12);
  EXPECT_NEAR(q.gain_norm, 3.0, 1e-14);
  EXPECT_NEAR(q.gain_spread, 6.0, 1e-14);
}

TEST(QualitySingle, LqOptimumIsTheScalarLqr) {
  // K = I/√r reaches the optimum n√r: the ratio is 1 ...
  for (const double r : {0.25, 1.0, 4.0}) {
    quality_options options;
    options.effort_weight = r;
    const VectorXcd d = VectorXcd::Constant(3, 1.0 / std::sqrt(r));
    const quality_report q = assess_single(MatrixXcd::Identity(3, 3), d, options);
    EXPECT_NEAR(q.lq_ratio, 1.0, 1e-12);
    // ... and it is the minimum of the scalar cost J(k) = (1 + r k²)/(2k)
    // (ė = −ke) over a fine grid of gains.
    double best = inf, best_k = 0.0;
    for (double kk = 0.01; kk < 10.0; kk += 1e-4) {
      const double jk = (1.0 + r * kk * kk) / (2.0 * kk);
      if (jk < best) best = jk, best_k = kk;
    }
    EXPECT_NEAR(3.0 * best, q.lq_optimum, 1e-6 * q.lq_optimum);
    EXPECT_NEAR(best_k, 1.0 / std::sqrt(r), 2e-4);
  }
}

TEST(QualityDouble, LqOptimumIsTheScalarLqr) {
  // ë = u, u = −k₁e − k₂ė from e₀ = 1, ė₀ = 0: RK4 cost minimised over (k₁, k₂)
  // by a shrinking pattern search; its minimum is √2 r^{1/4}.
  for (const double r : {0.5, 2.0}) {
    auto cost = [&](double k1, double k2) {
      MatrixXcd f(2, 2);
      f << 0.0, 1.0, -k1, -k2;
      MatrixXcd g(1, 2);
      g << k1, k2;
      return rk4_cost(f, g, 1, r, MatrixXcd::Identity(2, 2).leftCols(1));
    };
    double k1 = 1.0, k2 = 1.0, best = cost(k1, k2);
    for (double step = 0.25; step > 1e-4; step *= 0.5) {
      for (bool improved = true; improved;) {
        improved = false;
        for (const auto& [a, b] : {std::pair{step, 0.0}, {-step, 0.0}, {0.0, step}, {0.0, -step}}) {
          const double c = cost(k1 + a, k2 + b);
          if (c < best) best = c, k1 += a, k2 += b, improved = true;
        }
      }
    }
    quality_options options;
    options.effort_weight = r;
    const VectorXcd d1 = VectorXcd::Constant(2, k1), d2 = VectorXcd::Constant(2, k2);
    const quality_report q = assess_double(MatrixXcd::Identity(2, 2), d1, d2, options);
    EXPECT_NEAR(2.0 * best, q.lq_optimum, 1e-5 * q.lq_optimum) << "r = " << r;
    EXPECT_NEAR(q.lq_ratio, 1.0, 1e-5) << "r = " << r;
  }
}

TEST(QualityDouble, TransientPeakBracketsADenseSweep) {
  const auto loops = double_loops();
  ASSERT_GE(loops.size(), 5u);
  for (const auto& l : loops) {
    const quality_report q = assess_double(l.a, l.d1, l.d2);
    expect_peak(double_matrix(l.a, l.d1, l.d2), q.peak, l.name);
  }
}

TEST(QualityDouble, LqCostMatchesRk4Integration) {
  for (const auto& l : double_loops()) {
    const Eigen::Index n = l.a.rows();
    const double r = 0.5;
    quality_options options;
    options.effort_weight = r;
    const quality_report q = assess_double(l.a, l.d1, l.d2, options);
    MatrixXcd gain(n, 2 * n);
    gain << l.a * l.d1.asDiagonal(), l.a * l.d2.asDiagonal();
    MatrixXcd x0 = MatrixXcd::Zero(2 * n, n);
    x0.topRows(n) = MatrixXcd::Identity(n, n);
    const double integrated = rk4_cost(double_matrix(l.a, l.d1, l.d2), gain, n, r, x0);
    EXPECT_NEAR(q.lq_cost, integrated, 1e-6 * integrated) << l.name;
    EXPECT_GE(q.lq_ratio, 1.0 - 1e-9) << l.name;
    EXPECT_NEAR(q.gain_norm, norm2(gain), 1e-12 * q.gain_norm) << l.name;
  }
}

TEST(QualityDouble, StabilityRadiusAndDecay) {
  for (const auto& l : double_loops()) {
    const MatrixXcd m = double_matrix(l.a, l.d1, l.d2);
    const quality_report q = assess_double(l.a, l.d1, l.d2);
    const double brute = brute_radius(m);
    EXPECT_LE(q.stability_radius, brute * (1.0 + 1e-4)) << l.name;
    EXPECT_GE(q.stability_radius, brute * (1.0 - 1e-4)) << l.name;
    EXPECT_NEAR(q.relative_stability_radius, q.stability_radius / norm2(m),
                1e-12 * q.stability_radius);
    EXPECT_NEAR(q.decay_rate, decay_of(m), 1e-9 * q.decay_rate) << l.name;
    EXPECT_LE(q.certified_decay_rate, q.decay_rate) << l.name;
    EXPECT_GE(q.certified_decay_rate, 0.9 * q.decay_rate) << l.name;
  }
}

TEST(QualityDouble, DelayMarginSeparatesDecayFromGrowth) {
  std::mt19937_64 rng(9);
  for (const auto& l : double_loops()) {
    const Eigen::Index n = l.a.rows();
    const quality_report q = assess_double(l.a, l.d1, l.d2);
    if (!l.proportional) {
      EXPECT_FALSE(q.delay_margin.has_value()) << l.name;
      EXPECT_FALSE(q.delay_margin_reason.empty()) << l.name;
      continue;
    }
    ASSERT_TRUE(q.delay_margin.has_value()) << l.name << ": " << q.delay_margin_reason;
    const double tau = *q.delay_margin;
    // x = (e, ė): ẋ = [[0, I], [0, 0]] x(t) + [[0, 0], [−K₁, −K₂]] x(t − τ).
    MatrixXcd f0 = MatrixXcd::Zero(2 * n, 2 * n), f1 = MatrixXcd::Zero(2 * n, 2 * n);
    f0.topRightCorner(n, n) = MatrixXcd::Identity(n, n);
    f1.bottomLeftCorner(n, n) = -l.a * l.d1.asDiagonal();
    f1.bottomRightCorner(n, n) = -l.a * l.d2.asDiagonal();
    VectorXcd x0 = VectorXcd::Zero(2 * n);
    x0.head(n) = random_cvector(rng, n);
    const double horizon = 600.0 * tau;
    EXPECT_LT(tail_growth(simulate_delay(f0, f1, 0.95 * tau, x0, horizon)), 0.0) << l.name;
    EXPECT_GT(tail_growth(simulate_delay(f0, f1, 1.05 * tau, x0, horizon)), 0.0) << l.name;
  }
}

TEST(QualityDouble, SamplingLimitSeparatesDecayFromGrowth) {
  std::mt19937_64 rng(10);
  for (const auto& l : double_loops()) {
    const Eigen::Index n = l.a.rows();
    const quality_report q = assess_double(l.a, l.d1, l.d2);
    if (!l.proportional) {
      EXPECT_FALSE(q.sampling_limit.has_value()) << l.name;
      EXPECT_FALSE(q.sampling_limit_reason.empty()) << l.name;
      continue;
    }
    ASSERT_TRUE(q.sampling_limit.has_value()) << l.name << ": " << q.sampling_limit_reason;
    // ZOH of ë = u, u = −K₁e_k − K₂ė_k held over h:
    // e⁺ = e + hė + h²/2 u, ė⁺ = ė + h u.
    auto zoh = [&](double h) {
      const MatrixXcd k1 = l.a * l.d1.asDiagonal(), k2 = l.a * l.d2.asDiagonal();
      const MatrixXcd id = MatrixXcd::Identity(n, n);
      MatrixXcd s(2 * n, 2 * n);
      s << id - 0.5 * h * h * k1, h * id - 0.5 * h * h * k2, -h * k1, id - h * k2;
      return s;
    };
    VectorXcd x0 = random_cvector(rng, 2 * n);
    const double h = *q.sampling_limit;
    EXPECT_LT(tail_growth(iterate(zoh(0.95 * h), x0, 40000)), 0.0) << l.name;
    EXPECT_GT(tail_growth(iterate(zoh(1.05 * h), x0, 40000)), 0.0) << l.name;
  }
}

TEST(Quality, PreconditionsThrow) {
  const MatrixXcd a = MatrixXcd::Identity(3, 3);
  const VectorXcd d = VectorXcd::Ones(3);
  EXPECT_TRUE(catch_precondition([&] { (void)assess_single(MatrixXcd::Ones(3, 2), d); }).thrown);
  EXPECT_TRUE(catch_precondition([&] { (void)assess_single(a, VectorXcd::Ones(2)); }).thrown);
  VectorXcd bad = d;
  bad(1) = std::nan("");
  EXPECT_EQ(catch_precondition([&] { (void)assess_single(a, bad); }).field, "d/1");
  EXPECT_TRUE(catch_precondition([&] { (void)assess_double(a, d, bad); }).thrown);
  EXPECT_TRUE(catch_precondition([&] { (void)assess_double(a, VectorXcd::Ones(4), d); }).thrown);
  MatrixXcd bad_a = a;
  bad_a(0, 2) = inf;
  EXPECT_TRUE(catch_precondition([&] { (void)assess_single(bad_a, d); }).thrown);
  for (const double r : {0.0, -1.0, inf, std::nan("")}) {
    quality_options options;
    options.effort_weight = r;
    EXPECT_EQ(catch_precondition([&] { (void)assess_single(a, d, options); }).field,
              "effort_weight");
    EXPECT_EQ(catch_precondition([&] { (void)assess_double(a, d, d, options); }).field,
              "effort_weight");
  }
}

TEST(Quality, UnstableLoopGivesTheDocumentedReport) {
  const MatrixXcd a = MatrixXcd::Identity(3, 3);
  const VectorXcd d = (VectorXcd(3) << 1.0, -2.0, 3.0).finished();
  const quality_report q = assess_single(a, d);
  EXPECT_DOUBLE_EQ(q.decay_rate, -2.0);
  EXPECT_EQ(q.certified_decay_rate, -inf);
  EXPECT_EQ(q.peak.upper, inf);
  EXPECT_EQ(q.lq_cost, inf);
  EXPECT_EQ(q.stability_radius, 0.0);
  EXPECT_FALSE(q.delay_margin.has_value());
  EXPECT_FALSE(q.sampling_limit.has_value());
  EXPECT_FALSE(q.delay_margin_reason.empty());
  EXPECT_NEAR(q.gain_norm, 3.0, 1e-14);
  EXPECT_NEAR(q.gain_spread, 3.0, 1e-14);
  // Double: D₂ = −D₁ with D₁ = I makes ë = −e + ė, which grows.
  const VectorXcd ones = VectorXcd::Ones(3);
  const quality_report qd = assess_double(a, ones, -ones);
  EXPECT_LT(qd.decay_rate, 0.0);
  EXPECT_EQ(qd.lq_cost, inf);
  EXPECT_FALSE(qd.delay_margin.has_value());
}

TEST(Quality, InterruptStopsTheReport) {
  const transform t = transform::jacobi(6);
  const auto s = std::get<single_stabilizer>(stabilize_single(t));
  quality_options options;
  options.stop = interrupt([] { return true; });
  EXPECT_THROW((void)assess_single(t.inverse(), s.d, options), interrupted);
}

TEST(Quality, JacobiHundredIsStableAndConsistent) {
  const transform t = transform::jacobi(100, {}, transform::last_agent_first(100));
  const auto s = std::get<single_stabilizer>(stabilize_single(t));
  const quality_report q = assess_single(t.inverse(), s.d);
  EXPECT_GT(q.decay_rate, 0.0);
  EXPECT_LE(q.certified_decay_rate, q.decay_rate);
  EXPECT_GE(q.certified_decay_rate, 0.9 * q.decay_rate);
  EXPECT_LE(q.peak.upper, 1.01 * q.peak.lower);
  const MatrixXcd f = -t.inverse() * s.d.asDiagonal();
  EXPECT_NEAR(norm2(MatrixXcd(f * q.peak.time).exp()), q.peak.lower, 1e-8 * q.peak.lower);
  EXPECT_TRUE(std::isfinite(q.lq_cost));
  EXPECT_GT(q.stability_radius, 0.0);
  EXPECT_LE(q.stability_radius, q.decay_rate * (1.0 + 1e-12));
}

}  // namespace

namespace {

double svd_norm(const MatrixXcd& m) { return Eigen::JacobiSVD<MatrixXcd>(m).singularValues()(0); }

// Every point of the curve against ‖exp(F t_k)‖₂ computed directly with
// Eigen's MatrixFunctions and an SVD.
void expect_curve(const MatrixXcd& f, const transient_curve& c, double horizon, int points,
                  const std::string& name) {
  ASSERT_EQ(c.times.size(), static_cast<std::size_t>(points)) << name;
  ASSERT_EQ(c.norms.size(), static_cast<std::size_t>(points)) << name;
  for (std::size_t k = 0; k < c.times.size(); ++k) {
    const double t = horizon * static_cast<double>(k) / (points - 1);
    EXPECT_NEAR(c.times[k], t, 1e-12 * horizon) << name << " k = " << k;
    const double expected = svd_norm(MatrixXcd(f * t).exp());
    EXPECT_NEAR(c.norms[k], expected, 1e-5 * expected) << name << " t = " << t;
  }
}

}  // namespace

TEST(TransientCurve, SingleMatchesTheMatrixExponentialAtEveryPoint) {
  for (const auto& l : single_loops()) {
    const MatrixXcd k = l.a * l.d.asDiagonal();
    const double horizon = 6.0 / assess_single(l.a, l.d).decay_rate;
    expect_curve(-k, single_transient_curve(k, horizon, 41), horizon, 41, l.name);
  }
}

TEST(TransientCurve, DoubleMatchesTheMatrixExponentialAtEveryPoint) {
  for (const auto& l : double_loops()) {
    const MatrixXcd k1 = l.a * l.d1.asDiagonal(), k2 = l.a * l.d2.asDiagonal();
    const double horizon = 6.0 / assess_double(l.a, l.d1, l.d2).decay_rate;
    expect_curve(double_matrix(l.a, l.d1, l.d2), double_transient_curve(k1, k2, horizon, 33),
                 horizon, 33, l.name);
  }
}

// The curve's maximum lies below the report's guaranteed peak, and a grid
// through the peak's time reaches its attained lower end.
TEST(TransientCurve, StaysUnderThePeakAndReachesIt) {
  for (const auto& l : single_loops()) {
    const MatrixXcd k = l.a * l.d.asDiagonal();
    const quality_report q = assess_single(l.a, l.d);
    if (!(q.peak.time > 0.0)) continue;
    const transient_curve c = single_transient_curve(k, 2.0 * q.peak.time, 201);
    const double highest = *std::max_element(c.norms.begin(), c.norms.end());
    EXPECT_LE(highest, q.peak.upper * (1.0 + 1e-9)) << l.name;
    EXPECT_NEAR(c.norms[100], q.peak.lower, 1e-5 * q.peak.lower) << l.name;
  }
}

TEST(TransientCurve, PreconditionsThrow) {
  const MatrixXcd k = MatrixXcd::Identity(3, 3);
  EXPECT_THROW((void)single_transient_curve(MatrixXcd(2, 3), 1.0, 10), precondition_error);
  EXPECT_THROW((void)single_transient_curve(k, 0.0, 10), precondition_error);
  EXPECT_THROW((void)single_transient_curve(k, inf, 10), precondition_error);
  EXPECT_THROW((void)single_transient_curve(k, 1.0, 1), precondition_error);
  EXPECT_THROW((void)single_transient_curve(k, 1.0, max_transient_points + 1), precondition_error);
  MatrixXcd bad = k;
  bad(0, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW((void)single_transient_curve(bad, 1.0, 10), precondition_error);
  EXPECT_THROW((void)double_transient_curve(k, MatrixXcd::Identity(2, 2), 1.0, 10),
               precondition_error);
  const interrupt stop([] { return true; });
  EXPECT_THROW((void)single_transient_curve(k, 1.0, 100, stop), interrupted);
}
