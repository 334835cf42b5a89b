#pragma once
// Fixed-radius pair search on a uniform grid (docs/mathematics.md §4: only pairs closer
// than R interact). Cells of side `cell` are hashed into ~2n buckets and the
// agents counting-sorted by bucket, so a rebuild is O(n) with no allocation
// once the buffers have grown, and a query visits each agent's own cell and
// four forward neighbours: every pair closer than `cell` exactly once.
// Spatial hashing keeps this O(n) for any spread of the swarm (two far-apart
// clusters need no huge dense grid).
#include <cmath>
#include <cstdint>
#include <vector>

#include "formation/core/linalg.hpp"

namespace formation::core {

class neighbour_grid {
 public:
  // Sorts the positions z into cells of side cell_size (finite, > 0; z finite).
  void build(const cvector& z, double cell_size);

  [[nodiscard]] double cell_size() const noexcept { return cell_; }

  // Calls visit(i, j, z_i − z_j, |z_i − z_j|²) for every pair i ≠ j (each
  // unordered pair once, in no fixed order) with |z_i − z_j| < cell_size.
  template <class Visit>
  void for_each_close_pair(Visit&& visit) const;

 private:
  struct entry {
    complex position;
    std::int64_t cx;
    std::int64_t cy;
    int index;
  };
  [[nodiscard]] std::size_t bucket_of(std::int64_t cx, std::int64_t cy) const noexcept {
    // Teschner et al.'s spatial hash with large primes; mask_ + 1 is a power of two.
    const auto h =
        static_cast<std::uint64_t>(cx) * 73856093ULL ^ static_cast<std::uint64_t>(cy) * 19349663ULL;
    return static_cast<std::size_t>((h ^ (h >> 29)) & mask_);
  }

  double cell_ = 1.0;
  std::uint64_t mask_ = 0;
  std::vector<entry> sorted_;                // agents in bucket order
  std::vector<std::uint32_t> bucket_start_;  // bucket b holds sorted_[start[b], start[b+1])
  std::vector<std::size_t> bucket_of_agent_;
  std::vector<std::uint32_t> next_free_;
};

template <class Visit>
void neighbour_grid::for_each_close_pair(Visit&& visit) const {
  const double limit = cell_ * cell_;
  // Own cell (later entries only) and the forward half of the 8 neighbours.
  constexpr std::int64_t forward[4][2] = {{1, 0}, {-1, 1}, {0, 1}, {1, 1}};
  for (std::size_t a = 0; a < sorted_.size(); ++a) {
    const entry& p = sorted_[a];
    const std::size_t own = bucket_of(p.cx, p.cy);
    for (std::size_t b = a + 1; b < bucket_start_[own + 1]; ++b) {
      const entry& q = sorted_[b];
      if (q.cx != p.cx || q.cy != p.cy) continue;  // another cell in the same bucket
      const complex diff = p.position - q.position;
      const double d2 = std::norm(diff);
      if (d2 < limit) visit(p.index, q.index, diff, d2);
    }
    for (const auto& step : forward) {
      const std::int64_t nx = p.cx + step[0];
      const std::int64_t ny = p.cy + step[1];
      const std::size_t bucket = bucket_of(nx, ny);
      for (std::size_t b = bucket_start_[bucket]; b < bucket_start_[bucket + 1]; ++b) {
        const entry& q = sorted_[b];
        if (q.cx != nx || q.cy != ny) continue;
        const complex diff = p.position - q.position;
        const double d2 = std::norm(diff);
        if (d2 < limit) visit(p.index, q.index, diff, d2);
      }
    }
  }
}

// Exact min over pairs of |z_i − z_j| (+∞ for fewer than two agents), by
// grid searches of growing cell size starting at `first_cell`: the first
// grid that finds any pair closer than its cell also holds the closest pair.
[[nodiscard]] double min_pair_distance(const cvector& z, double first_cell, neighbour_grid& grid);

}  // namespace formation::core
