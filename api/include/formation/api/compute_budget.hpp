#pragma once
// The compute budget of one request (docs/security.md, "Compute budgets"):
// the deadline of limits::max_compute_seconds, the client's disconnection
// and a cancel flag, handed to the core as the core::interrupt that every
// long loop asks; and the cost model that refuses, before anything runs, the
// work the budget could not pay for.
#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <utility>

#include "formation/api/limits.hpp"
#include "formation/api/problem.hpp"
#include "formation/core/interrupt.hpp"
#include "formation/core/stabilizer.hpp"

namespace formation::core {
enum class design_objective;  // stabilizer_design.hpp
}  // namespace formation::core

namespace formation::api {

class compute_budget {
 public:
  using clock = std::chrono::steady_clock;
  enum class verdict { go_on, deadline, abandoned, cancelled };

  // The clock starts now. `abandoned` (the transport's, null: never) and
  // `cancel` (a job's, null: never) must outlive the budget.
  explicit compute_budget(const limits& bounds,
                          std::shared_ptr<const std::atomic<bool>> abandoned = nullptr,
                          const std::atomic<bool>* cancel = nullptr);
  compute_budget(const compute_budget&) = delete;
  compute_budget& operator=(const compute_budget&) = delete;

  // What stops the computation now, if anything: a cancel first, then a
  // disconnected client, then the deadline.
  [[nodiscard]] verdict check() const;
  // The interrupt for core options; refers to *this, which must outlive it.
  [[nodiscard]] core::interrupt interrupt() const;

  // Time the computing thread spent not computing (a live stream waiting on
  // its pacer): it does not count against the deadline.
  void exclude(clock::duration waited);
  [[nodiscard]] double seconds_used() const;
  [[nodiscard]] double limit_seconds() const noexcept { return limit_seconds_; }

  // Admission: a 422 too-costly when `reference_seconds` (the cost model's
  // estimate on the reference machine) divided by limits::compute_speed
  // exceeds what is left of the budget. `what` names the work.
  void admit(double reference_seconds, const std::string& what) const;
  // Whether admit() would let `reference_seconds` through.
  [[nodiscard]] bool affordable(double reference_seconds) const;

  // The problem of a computation that threw core::interrupted, from check():
  // 422 deadline-exceeded, 499 client-disconnected or 409 cancelled.
  [[nodiscard]] api_error interrupted_problem() const;
  // One line for a stored run's "detail", from check().
  [[nodiscard]] std::string stop_detail() const;

  // Runs f(); a core::interrupted thrown by it becomes interrupted_problem().
  // The one place where the core's interruption is mapped for a request.
  template <class F>
  auto run(F&& f) const -> decltype(f()) {
    try {
      return std::forward<F>(f)();
    } catch (const core::interrupted&) {
      throw interrupted_problem();
    }
  }

 private:
  clock::time_point start_;
  double limit_seconds_;
  double speed_;
  std::atomic<clock::rep> excluded_{0};
  std::shared_ptr<const std::atomic<bool>> abandoned_;
  const std::atomic<bool>* cancel_;
};

// The cost model, in seconds on the reference machine (one core of the
// development machine, Release build; docs/security.md gives the
// measurements behind each coefficient).
namespace cost {

// The stabilizer's first attempt: the unit-step D above
// core::unit_step_first_above agents (O(n³)), the greedy and the component
// search below.
[[nodiscard]] double stabilizer_first_try(int n, bool real);
// The level D, O(n³): what a failed unit-step D leads to first.
[[nodiscard]] double level_candidate(int n, bool real);
// The greedy search with its polish, O(n⁴): what a failed unit-step and
// level D lead to.
[[nodiscard]] double greedy_search(int n, bool real);
// The component search with its polish, O(n³) by its work budget: for an A
// with structural zeros, up to core::component_search_up_to agents.
[[nodiscard]] double component_search(int n, bool real);
// The one of the two searches that `kind` names.
[[nodiscard]] double search(int n, bool real, core::search_kind kind);
// A stabilizer's check from scratch: eigenvalues twice and a Lyapunov
// certificate, of n×n (single) or 2n×2n (double integrator).
[[nodiscard]] double verification(int n, bool double_integrator);
// A transient curve of `points` grid points: one matrix exponential and a
// product per point, of n×n (single) or 2n×2n (double integrator).
[[nodiscard]] double transient_curve(int n, bool double_integrator, bool real, int points);
// What a design objective adds after the construction (core::design_single):
// the lq descents (slower with a rate, whose kink shortens their steps), the
// transient descent, or the assign objective's Newton starts; 0 for margin.
[[nodiscard]] double design_objective(int n, bool real, core::design_objective objective,
                                      bool with_rate);
// The quality report of a stabilizer: Lyapunov solves, the guaranteed
// transient peak's march, the stability radius and the margins, of n×n
// (single) or 2n×2n (double integrator).
[[nodiscard]] double quality_report(int n, bool double_integrator, bool real);
// core::analyze: two eliminations, the spectrum and the condition number,
// plus one LU per leading block past the first `nonzero_pivots` (O(n⁴)).
[[nodiscard]] double analysis(int n, int nonzero_pivots);

}  // namespace cost
}  // namespace formation::api
