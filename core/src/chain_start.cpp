#include "chain_start.hpp"

#include <cmath>

#include "formation/core/spectrum.hpp"
#include "formation/core/transform_analysis.hpp"

namespace formation::core::detail {
namespace {

constexpr double shrink = 0.7;
constexpr double smallest_step = 1e-12;

bool leading_block_stable(const cmatrix& m, const std::vector<int>& ordering, const cvector& d,
                          Eigen::Index size) {
  cmatrix block(size, size);
  for (Eigen::Index i = 0; i < size; ++i) {
    const auto row = ordering[static_cast<std::size_t>(i)];
    for (Eigen::Index j = 0; j < size; ++j) {
      block(i, j) = d(row) * m(row, ordering[static_cast<std::size_t>(j)]);
    }
  }
  const cvector lambda = eigenvalues(block);
  return lambda.real().minCoeff() > stability_threshold(lambda);
}

}  // namespace

std::optional<cvector> chain_start(const cmatrix& m, const interrupt& stop) {
  const std::optional<nested_elimination> nested = nested_ordering(m, stop);
  if (!nested) return std::nullopt;
  const Eigen::Index n = m.rows();
  cvector d = cvector::Zero(n);
  double step = 1.0;
  for (Eigen::Index k = 0; k < n; ++k) {
    const complex pivot = nested->pivots(k);
    const complex direction = std::conj(pivot) / std::abs(pivot);
    const auto index = nested->ordering[static_cast<std::size_t>(k)];
    while (true) {
      stop.check("the chain start of the lq descent");
      d(index) = step * direction;
      if (leading_block_stable(m, nested->ordering, d, k + 1)) break;
      step *= shrink;
      if (step < smallest_step) return std::nullopt;
    }
  }
  return d;
}

}  // namespace formation::core::detail
