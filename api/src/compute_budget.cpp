#include "formation/api/compute_budget.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "formation/core/stabilizer.hpp"
#include "formation/core/stabilizer_design.hpp"

namespace formation::api {
namespace {

std::string seconds_text(double s) {
  std::ostringstream out;
  out.precision(3);
  out << s << " s";
  return out.str();
}

}  // namespace

compute_budget::compute_budget(const limits& bounds,
                               std::shared_ptr<const std::atomic<bool>> abandoned,
                               const std::atomic<bool>* cancel)
    : start_(clock::now()),
      limit_seconds_(bounds.max_compute_seconds),
      speed_(bounds.compute_speed > 0.0 ? bounds.compute_speed : 1.0),
      abandoned_(std::move(abandoned)),
      cancel_(cancel) {}

double compute_budget::seconds_used() const {
  const clock::duration used = clock::now() - start_ - clock::duration(excluded_.load());
  return std::chrono::duration<double>(used).count();
}

void compute_budget::exclude(clock::duration waited) { excluded_ += waited.count(); }

compute_budget::verdict compute_budget::check() const {
  if (cancel_ && cancel_->load()) return verdict::cancelled;
  if (abandoned_ && abandoned_->load()) return verdict::abandoned;
  if (seconds_used() > limit_seconds_) return verdict::deadline;
  return verdict::go_on;
}

core::interrupt compute_budget::interrupt() const {
  return core::interrupt([this] { return check() != verdict::go_on; });
}

bool compute_budget::affordable(double reference_seconds) const {
  return !(reference_seconds / speed_ > limit_seconds_ - seconds_used());
}

void compute_budget::admit(double reference_seconds, const std::string& what) const {
  if (affordable(reference_seconds)) return;
  const double estimate = reference_seconds / speed_;
  const double left = limit_seconds_ - seconds_used();
  throw api_error(422, "too-costly", "Too costly",
                  what + " would take about " + seconds_text(estimate) +
                      " of computing time, over the " + seconds_text(std::max(0.0, left)) +
                      " left of this request's limit of " + seconds_text(limit_seconds_) +
                      " (--max-compute-seconds)");
}

std::string compute_budget::stop_detail() const {
  switch (check()) {
    case verdict::cancelled:
      return "cancelled while computing";
    case verdict::abandoned:
      return "the client disconnected while it was computing";
    case verdict::deadline:
    case verdict::go_on:
      break;
  }
  return "stopped: the computation reached the limit of " + seconds_text(limit_seconds_) +
         " of computing time (--max-compute-seconds)";
}

api_error compute_budget::interrupted_problem() const {
  switch (check()) {
    case verdict::cancelled:
      return {409, "cancelled", "Cancelled", stop_detail()};
    case verdict::abandoned:
      // Nobody reads it: the status names the case in the access log.
      return {499, "client-disconnected", "Client disconnected", stop_detail()};
    case verdict::deadline:
    case verdict::go_on:
      break;
  }
  return {422, "deadline-exceeded", "Deadline exceeded", stop_detail()};
}

namespace cost {
namespace {

// Measured coefficients (docs/security.md, "Compute budgets"): seconds per
// n³ or n⁴ on the reference machine, real arithmetic; the complex path
// costs `complex_factor` times as much.
constexpr double unit_step_per_n3 = 44e-9;  // pivots, 4 eigen-solves, verification
constexpr double levels_per_n3 = 50e-9;     // Schur complements, about 12 eigen-solves
constexpr double greedy_per_n4 = 1.3e-7;    // the search and its polish
// The component search at its work budget (four draws of core's
// component_work_per_n3 n³ of trial eigen-solves, about 1.5 ns each) and
// its polish.
constexpr double components_per_n3 = 0.25e-6;
constexpr double verify_per_n3 = 25e-9;     // 2 eigen-solves and a certificate
constexpr double analysis_per_n3 = 20e-9;   // eliminations, spectrum, two SVDs, the matching
constexpr double block_lu_per_n4 = 2.0e-9;  // complex: Σ_k LU of the k×k block, per n⁴/4
constexpr double complex_factor = 3.0;
constexpr double curve_point_per_n3 = 0.5e-9;  // one product and a norm bracket, real
// Per point whatever n: a norm bracket that widens to a block of 8 solves
// 8 × 8 eigenproblems, which dominate below n ≈ 25.
constexpr double curve_point_fixed = 4e-6;

// The design objectives, per n³ (docs/security.md): two BFGS descents of at
// most 200 steps, each step an O(n³) Schur form and Lyapunov solves, and
// with a rate many more trials per step; the sampled peak's descent; Newton
// on the eigenvalues from up to eight starts, for a real d and then a
// complex one.
constexpr double lq_per_n3 = 5e-6;
constexpr double lq_with_rate_per_n3 = 20e-6;
constexpr double transient_per_n3 = 25e-6;
constexpr double transient_complex_factor = 4.0;
constexpr double assign_per_n3 = 300e-6;
// The quality report: its march over t, rate bisection and level sets, for a
// D whose loop is near normal (a far from normal one takes up to 4× longer:
// the march is longer; the deadline stops it).
constexpr double report_per_n3 = 0.1e-6;

double cube(int n) { return std::pow(static_cast<double>(n), 3.0); }
double fourth(int n) { return std::pow(static_cast<double>(n), 4.0); }

}  // namespace

double greedy_search(int n, bool real) {
  return greedy_per_n4 * fourth(n) * (real ? 1.0 : complex_factor);
}

double component_search(int n, bool real) {
  return components_per_n3 * cube(n) * (real ? 1.0 : complex_factor);
}

double level_candidate(int n, bool real) {
  return levels_per_n3 * cube(n) * (real ? 1.0 : complex_factor);
}

double stabilizer_first_try(int n, bool real) {
  if (n > core::unit_step_first_above) {
    return unit_step_per_n3 * cube(n) * (real ? 1.0 : complex_factor);
  }
  return greedy_search(n, real) + component_search(n, real);
}

double search(int n, bool real, core::search_kind kind) {
  return kind == core::search_kind::components ? component_search(n, real) : greedy_search(n, real);
}

double verification(int n, bool double_integrator) {
  // The double integrator's 2n×2n closed loop is complex: 8× the n³, 3× complex.
  return verify_per_n3 * cube(n) * (double_integrator ? 8.0 * complex_factor + 1.0 : 1.0);
}

double transient_curve(int n, bool double_integrator, bool real, int points) {
  // The exponential is about twenty products; 2n×2n is 8× the n³.
  return (curve_point_per_n3 * cube(n) + curve_point_fixed) * (points + 20.0) *
         (real ? 1.0 : complex_factor) * (double_integrator ? 8.0 : 1.0);
}

double design_objective(int n, bool real, core::design_objective objective, bool with_rate) {
  const double complex_work = real ? 1.0 : complex_factor;
  switch (objective) {
    case core::design_objective::margin:
      return 0.0;
    case core::design_objective::lq:
      return (with_rate ? lq_with_rate_per_n3 : lq_per_n3) * cube(n) * complex_work;
    case core::design_objective::transient:
      return transient_per_n3 * cube(n) * (real ? 1.0 : transient_complex_factor);
    case core::design_objective::assign:
      return assign_per_n3 * cube(n) * complex_work;
  }
  return 0.0;
}

double quality_report(int n, bool double_integrator, bool real) {
  // The double integrator's 2n×2n loop is complex: 8× the n³, 3× complex.
  return report_per_n3 * cube(n) *
         (double_integrator ? 8.0 * complex_factor : (real ? 1.0 : complex_factor));
}

double analysis(int n, int nonzero_pivots) {
  const double tail = fourth(n) - fourth(std::clamp(nonzero_pivots, 0, n));
  return analysis_per_n3 * cube(n) + block_lu_per_n4 * tail / 4.0;
}

}  // namespace cost
}  // namespace formation::api
