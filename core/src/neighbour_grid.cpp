#include "formation/core/neighbour_grid.hpp"

#include <algorithm>
#include <bit>
#include <limits>

#include "formation/core/error.hpp"

namespace formation::core {
namespace {

// Cell coordinates are clamped far inside int64, so a diverging swarm merges
// into boundary cells (slower, still exact) instead of overflowing.
std::int64_t cell_coordinate(double x, double cell) {
  constexpr double bound = 1125899906842624.0;  // 2^50
  return static_cast<std::int64_t>(std::clamp(std::floor(x / cell), -bound, bound));
}

}  // namespace

void neighbour_grid::build(const cvector& z, double cell_size) {
  if (!(std::isfinite(cell_size) && cell_size > 0.0)) {
    throw precondition_error("cell_size", "the grid's cell size must be finite and positive");
  }
  require_finite(z, "z");
  cell_ = cell_size;
  const auto n = static_cast<std::size_t>(z.size());
  const std::size_t buckets = std::bit_ceil(std::max<std::size_t>(2 * n, 16));
  mask_ = buckets - 1;
  bucket_start_.assign(buckets + 1, 0);
  bucket_of_agent_.resize(n);
  sorted_.resize(n);
  // Counting sort by bucket: count, prefix sums, place.
  for (std::size_t i = 0; i < n; ++i) {
    const complex p = z(static_cast<Eigen::Index>(i));
    const std::size_t b =
        bucket_of(cell_coordinate(p.real(), cell_), cell_coordinate(p.imag(), cell_));
    bucket_of_agent_[i] = b;
    ++bucket_start_[b + 1];
  }
  for (std::size_t b = 0; b < buckets; ++b) bucket_start_[b + 1] += bucket_start_[b];
  std::vector<std::uint32_t>& next = next_free_;
  next.assign(bucket_start_.begin(), bucket_start_.end() - 1);
  for (std::size_t i = 0; i < n; ++i) {
    const complex p = z(static_cast<Eigen::Index>(i));
    sorted_[next[bucket_of_agent_[i]]++] = {p, cell_coordinate(p.real(), cell_),
                                            cell_coordinate(p.imag(), cell_), static_cast<int>(i)};
  }
}

double min_pair_distance(const cvector& z, double first_cell, neighbour_grid& grid) {
  if (z.size() < 2) return std::numeric_limits<double>::infinity();
  double cell = first_cell;
  for (;;) {
    grid.build(z, cell);
    double best2 = std::numeric_limits<double>::infinity();
    grid.for_each_close_pair([&](int, int, complex, double d2) { best2 = std::min(best2, d2); });
    if (std::isfinite(best2)) return std::sqrt(best2);
    // No pair closer than the cell: coarser cells until one is. Two agents
    // at distance d share adjacent cells once cell > d, so this ends.
    cell *= 8.0;
    if (!std::isfinite(cell)) return std::numeric_limits<double>::infinity();
  }
}

}  // namespace formation::core
