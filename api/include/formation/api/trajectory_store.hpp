#pragma once
// A simulation's trajectory in the store, a chunk of consecutive samples at
// a time (store::trajectory_chunk): written as the run takes them, read
// back as samples (replays, plots) or as the bodies of GET …/trajectory,
// never whole. Chunks hold about chunk_sample_agents samples × agents each,
// so that what one read holds is bounded whatever the run's length
// (docs/security.md, "Memory").
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "formation/api/store.hpp"
#include "formation/core/simulation.hpp"

namespace formation::api {

inline constexpr long chunk_sample_agents = 16'384;

// Samples in each chunk of a run of n agents (at least one).
[[nodiscard]] long samples_per_chunk(long n) noexcept;

// The chunk's text for samples [begin, end), in the format of json_text.hpp.
[[nodiscard]] trajectory_chunk chunk_of(const std::vector<core::simulation_sample>& samples,
                                        std::size_t begin, std::size_t end);

// The samples a chunk holds (an infinite min_distance is stored as null).
// Throws nlohmann::json's errors on text that is not a trajectory chunk.
[[nodiscard]] std::vector<core::simulation_sample> samples_of(const trajectory_chunk& chunk);

// Writes a run's trajectory as it goes (core::simulation_options::
// sample_sink): each chunk is stored once it is full, so that only one
// chunk's text waits here, and a run that is interrupted (the process
// killed) keeps what it had stored. store_full from append() when the limit
// is reached.
class trajectory_writer {
 public:
  trajectory_writer(store& db, std::string id);
  void append(const core::simulation_sample& s);
  // The last chunk (an empty one for a run without samples).
  void finish();
  // The same chunk, not stored, for store::replace_with_last_chunk (none
  // when every sample is stored already).
  struct last_chunk {
    std::int64_t index = 0;
    trajectory_chunk chunk;
  };
  [[nodiscard]] std::optional<last_chunk> take_last();
  // What was stored is removed (a failed run has no trajectory).
  void abandon() noexcept;

 private:
  void flush();

  store& db_;
  std::string id_;
  trajectory_chunk pending_;  // the text of the samples not stored yet
  std::size_t pending_samples_ = 0;
  std::size_t per_chunk_ = 0;
  std::int64_t next_index_ = 0;
};

// Writes samples as id's trajectory, a chunk at a time, after removing any
// trajectory id had. A run without samples gets one empty chunk: it has a
// trajectory, with no samples. On a failure (store_full) what was written
// is removed, and the error goes on.
void store_trajectory(store& db, const std::string& id,
                      const std::vector<core::simulation_sample>& samples);

// Calls each_chunk with id's chunks in order, one held at a time, until it
// returns false or the chunks end; false when there is no trajectory.
bool for_each_chunk(
    store& db, const std::string& id,
    const std::function<bool(const std::vector<core::simulation_sample>&)>& each_chunk);

// The body of GET …/trajectory, a piece at a time (response::body_pieces):
// the JSON object {"t":[…],"z":[…],"xi":[…],("velocity":[…],)"error":[…],
// "min_distance":[…]}, or CSV with one line per sample and agent.
using body_pieces = std::function<std::optional<std::string>()>;
[[nodiscard]] body_pieces trajectory_json_pieces(store& db, std::string id);
[[nodiscard]] body_pieces trajectory_csv_pieces(store& db, std::string id);

}  // namespace formation::api
