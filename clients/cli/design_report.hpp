#pragma once
// formation-cli's design options and their printing: the pairing of
// coordinates and agents, the design objective and the quality report of a
// D (docs/stabilizers.md). Parsing errors are precondition_errors naming
// the option, as the rest of formation-cli's.
#include <ostream>
#include <string>
#include <vector>

#include "formation/core/quality.hpp"
#include "formation/core/stabilizer.hpp"
#include "formation/core/stabilizer_design.hpp"

namespace formation::cli {

// --pairing: "given" (coordinate k driven by agent k, the paper's law),
// "matched" (found by the construction) or σ as "s0,s1,…" (a permutation
// of 0 … n−1: coordinate k driven by agent σ[k]).
void read_pairing(const std::string& text, int n, core::stabilizer_options& options);

// --pairing for a caller's D (--verify): "given" or an explicit σ; empty for
// the identity. "matched" is refused: it names a search, not a pairing.
[[nodiscard]] std::vector<int> pairing_for_verification(const std::string& text, int n);

// --objective: margin, lq, transient or assign.
[[nodiscard]] core::design_objective parse_objective(const std::string& name);

// σ of n agents as a line of the stabilizer's section; empty is the identity.
void print_pairing(std::ostream& out, const std::vector<int>& sigma, int n);

// How the objective shaped D: the descent of lq and transient, the
// residual and conditioning of assign; nothing for margin.
void print_design(std::ostream& out, const core::designed_single& design);

// The quality report of a loop, under `title`.
void print_quality(std::ostream& out, const std::string& title, const core::quality_report& q);

}  // namespace formation::cli
