#pragma once
// Internal: what both store engines make of a document the same way.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "formation/api/store.hpp"

namespace formation::api::detail {

// The "status" of a document that has one (simulations), kept in a column
// of its own so that start-up and queries never run SQL over documents.
std::optional<std::string> status_of(const nlohmann::json& body);

// Resource ids: the kind's first two letters and 16 hex digits of splitmix64
// over a random seed ("tr_…" for a transform). Unguessable enough for a
// local service and unique in practice, also between servers sharing one
// database; the id column's UNIQUE constraint catches the rest. Not
// thread-safe: the engines call it under their lock.
class id_generator {
 public:
  id_generator();
  std::string next(const std::string& kind);

 private:
  std::uint64_t state_;
};

// A lease's length in whole milliseconds, as the expiry columns count.
std::int64_t lease_milliseconds(double seconds);

// What --max-stored-bytes counts for a queued sweep run, before its result.
inline constexpr std::size_t sweep_run_row_bytes = 96;

// A row of SELECT state, count(*) … GROUP BY state added to `counts`.
void add_sweep_count(store::sweep_counts& counts, const std::string& state, std::int64_t n);

// The trajectory columns by name, in the order of trajectory_chunk's members;
// nullptr for another name.
const char* trajectory_column(const std::string& name);

}  // namespace formation::api::detail
