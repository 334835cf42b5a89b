#pragma once
// A diagonal stabilizer designed for an objective, with its pairing and
// its quality report together (docs/stabilizers.md).
//
// The construction (stabilizer.hpp) finds a D that stabilizes, for the
// chosen pairing σ; the objective then shapes it:
//   margin     the construction's own result: ρ = min Re λ / max |λ| is
//              maximised (polished unless told otherwise) and a rate scales it;
//   lq         J = tr P, KᴴP + PK = I + r·KᴴK (the LQ cost over the unit
//              initial errors), minimised over the diagonal from the
//              construction's D; a rate is a constraint decay_rate ≥ rate;
//   transient  the sampled transient peak of e^{−Kt}, minimised the same way,
//              then scaled to the rate (the peak is scale-free);
//   assign     eig(DPΦ⁻¹) equal to a given spectrum in the open right half
//              plane (eigenvalue_assignment.hpp), for the pairing asked
//              ("matched" takes the first maximum-product matching); no rate.
// K = Φ⁻¹DP is the z-domain gain. Every result is verified from scratch and
// assessed (quality.hpp) as it is returned.
#include <optional>
#include <string_view>
#include <vector>

#include "formation/core/double_integrator.hpp"
#include "formation/core/eigenvalue_assignment.hpp"
#include "formation/core/objectives.hpp"
#include "formation/core/quality.hpp"
#include "formation/core/stabilizer.hpp"

namespace formation::core {

enum class design_objective { margin, lq, transient, assign };

struct design_options {
  // The construction: field, pairing, polish, stop, the budget hooks. Its
  // `rate` is the design's rate (see above for each objective).
  stabilizer_options construction;
  design_objective objective = design_objective::margin;
  double effort_weight = 1.0;  // r of the LQ cost (objective and report), finite and > 0
  int max_iterations = 200;    // descent steps for lq and transient
  cvector spectrum;            // assign: the n eigenvalues wanted, every Re > 0
  // false: the result's quality report is not computed (left
  // default-constructed), for a caller that only runs the gain, such as a
  // simulation; at n = 300 the report costs seconds.
  bool assess = true;
};

struct designed_single {
  single_stabilizer stabilizer;  // d, σ, ordering, verification
  design_objective objective = design_objective::margin;
  std::optional<optimised_gain> descent;  // lq and transient: how the descent went
  std::optional<assignment> assigned;     // assign: residual, condition, starts
  quality_report quality;                 // of K = Φ⁻¹DP (when design_options::assess)
};

struct designed_double {
  double_stabilizer stabilizer;  // D₁ (with σ), γ, D₂ = γD₁, the 2n×2n verification
  quality_report quality;        // of the 2n×2n loop (when design_options::assess)
};

[[nodiscard]] stabilization<designed_single> design_single(const transform& t,
                                                           const design_options& options);

// D₁ by the margin construction and γ as stabilize_double chooses it; the
// other objectives are defined for single integrators only
// (precondition_error("objective") otherwise).
[[nodiscard]] stabilization<designed_double> design_double(const transform& t,
                                                           const design_options& options,
                                                           std::optional<double> gamma);

// The quality report of ė = −Φ⁻¹DP e: K = A·D·P = (A·P)·diag(d′) with
// d′_{σ(k)} = d_k, so the report of the column-permuted A with d′.
[[nodiscard]] quality_report assess_paired_single(const cmatrix& inverse, const cvector& d,
                                                  const std::vector<int>& pairing,
                                                  const quality_options& options = {});
[[nodiscard]] quality_report assess_paired_double(const cmatrix& inverse, const cvector& d1,
                                                  const cvector& d2,
                                                  const std::vector<int>& pairing,
                                                  const quality_options& options = {});

[[nodiscard]] std::string_view to_string(design_objective objective) noexcept;

}  // namespace formation::core
