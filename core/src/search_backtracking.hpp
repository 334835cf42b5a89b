#pragma once
// Internal: the backtracking that both searches over orderings share
// (greedy_builder.hpp, component_search.cpp). A step whose ρ collapses
// (falls under collapse_ratio of the previous one) usually means an earlier
// choice left a hard index behind: the search steps back, bans that choice
// and tries the next best, within min(n, max_backtracks) backtracks over
// the last max_history steps. Past a few, further backtracks at the last
// steps of a large n each cost a round of trials and rarely find a better
// step.
#include <cstddef>
#include <deque>
#include <sstream>
#include <string>
#include <utility>

namespace formation::core::detail {

inline constexpr double collapse_ratio = 0.2;
inline constexpr std::size_t max_history = 8;
inline constexpr int max_backtracks = 32;

[[nodiscard]] inline std::string stuck_reason(std::size_t block_size) {
  std::ostringstream msg;
  msg << "no remaining index extends the stable " << block_size << "x" << block_size
      << " block (every Schur pivot vanishes or no step size keeps the spectrum in the right"
      << " half plane)";
  return msg.str();
}

enum class step_verdict { take, stepped_back, stuck };

// After a step was searched for: with none found (`stuck`) or one whose ρ
// collapsed, the state before the last step is restored and the index that
// step chose banned, while backtracks are left; stuck otherwise (with
// `reason`). A step to take is taken from a state kept first. `State` has
// members `chosen` and `banned`.
template <class State>
step_verdict judge_step(State& state, std::deque<State>& history, int& backtracks_left, bool stuck,
                        bool collapsed, std::string& reason) {
  if ((stuck || collapsed) && !history.empty() && backtracks_left > 0) {
    const std::size_t before = history.back().chosen.size();
    const int undone = before < state.chosen.size() ? state.chosen[before] : -1;
    state = std::move(history.back());
    history.pop_back();
    state.banned.push_back(undone);
    --backtracks_left;
    return step_verdict::stepped_back;
  }
  if (stuck) {
    reason = stuck_reason(state.chosen.size());
    return step_verdict::stuck;
  }
  history.push_back(state);
  if (history.size() > max_history) history.pop_front();
  return step_verdict::take;
}

}  // namespace formation::core::detail
