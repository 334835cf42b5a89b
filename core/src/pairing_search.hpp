#pragma once
// Internal: the pairing layer of stabilize_single (stabilizer.hpp,
// pairing.hpp). The construction of docs/mathematics.md §3 runs unchanged on B = PA;
// this layer chooses σ, permutes, and verifies the result on A itself.
#include <vector>

#include "formation/core/stabilizer.hpp"

namespace formation::core::detail {

// The construction for the identity pairing, on the matrix it is given.
using construction = stabilization<single_stabilizer> (*)(const cmatrix&,
                                                          const stabilizer_options&);

// D for B = PA by `build`, then verified from scratch on A with σ:
// eig(D·PA), eig(−A·D·P) and the certificate of D·PA.
[[nodiscard]] stabilization<single_stabilizer> stabilize_paired(const cmatrix& inverse,
                                                                const std::vector<int>& sigma,
                                                                const stabilizer_options& options,
                                                                construction build);

// pairing_choice::matched: the tied maximum-product matchings, the best by
// pairing_score, then improving swaps (stabilizer.hpp). When every matched
// pairing fails, the identity is tried before giving up.
[[nodiscard]] stabilization<single_stabilizer> stabilize_matched(const cmatrix& inverse,
                                                                 const stabilizer_options& options,
                                                                 construction build);

}  // namespace formation::core::detail
