#include "formation/api/store.hpp"

#include <algorithm>
#include <array>
#include <random>

#include "formation/api/postgres_store.hpp"
#include "formation/api/sqlite_store.hpp"
#include "store_rows.hpp"

namespace formation::api {

std::optional<nlohmann::json> store::get(const std::string& kind, const std::string& id) {
  const std::optional<std::string> text = get_text(kind, id);
  if (!text) return std::nullopt;
  return nlohmann::json::parse(*text);
}

void store::check_room(std::int64_t used, std::size_t bytes) const {
  const std::int64_t max = max_bytes_;
  if (max <= 0 || used + static_cast<std::int64_t>(bytes) <= max) return;
  throw store_full("the store holds " + std::to_string(used) + " bytes; " + std::to_string(bytes) +
                   " more would pass its limit of " + std::to_string(max) +
                   " bytes (--max-stored-bytes)");
}

std::unique_ptr<store> open_store(const std::string& location) {
  if (location.starts_with("postgresql://") || location.starts_with("postgres://")) {
    return std::make_unique<postgres_store>(location);
  }
  return std::make_unique<sqlite_store>(location);
}

namespace detail {

std::optional<std::string> status_of(const nlohmann::json& body) {
  const auto found = body.find("status");
  if (found == body.end() || !found->is_string()) return std::nullopt;
  return found->get<std::string>();
}

id_generator::id_generator() : state_(std::random_device{}()) {
  state_ = (state_ << 32) ^ std::random_device{}();
}

std::string id_generator::next(const std::string& kind) {
  std::uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  z ^= z >> 31;
  static constexpr char digits[] = "0123456789abcdef";
  std::string id = kind.substr(0, 2) + "_";
  for (int shift = 60; shift >= 0; shift -= 4) id += digits[(z >> shift) & 0xF];
  return id;
}

std::int64_t lease_milliseconds(double seconds) {
  return static_cast<std::int64_t>(seconds * 1000.0);
}

void add_sweep_count(store::sweep_counts& counts, const std::string& state, std::int64_t n) {
  if (state == "queued") counts.queued += n;
  if (state == "claimed") counts.claimed += n;
  if (state == "done") counts.done += n;
  if (state == "cancelled") counts.cancelled += n;
}

const char* trajectory_column(const std::string& name) {
  static constexpr std::array<const char*, 6> columns = {"t",        "z",     "xi",
                                                         "velocity", "error", "min_distance"};
  const auto found = std::find(columns.begin(), columns.end(), name);
  return found == columns.end() ? nullptr : *found;
}

}  // namespace detail
}  // namespace formation::api
