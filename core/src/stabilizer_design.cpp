#include "formation/core/stabilizer_design.hpp"

#include <cmath>
#include <string>
#include <utility>

#include "formation/core/error.hpp"
#include "formation/core/pairing.hpp"
#include "formation/core/verification.hpp"

namespace formation::core {
namespace {

// K = A·D·P = (A·P)·diag(d′): column σ(k) of A·P is column k of A, d′_{σ(k)} = d_k.
std::pair<cmatrix, cvector> unpaired(const cmatrix& inverse, const cvector& d,
                                     const std::vector<int>& pairing) {
  cmatrix columns(inverse.rows(), inverse.cols());
  cvector moved(d.size());
  for (std::size_t k = 0; k < pairing.size(); ++k) {
    const auto from = static_cast<Eigen::Index>(k);
    const auto to = static_cast<Eigen::Index>(pairing[k]);
    columns.col(to) = inverse.col(from);
    moved(to) = d(from);
  }
  return {std::move(columns), std::move(moved)};
}

void require_effort_weight(double r) {
  if (!(std::isfinite(r) && r > 0.0)) {
    throw precondition_error("effort_weight", "effort_weight must be a finite positive number");
  }
}

}  // namespace

std::string_view to_string(design_objective objective) noexcept {
  switch (objective) {
    case design_objective::margin:
      return "margin";
    case design_objective::lq:
      return "lq";
    case design_objective::transient:
      return "transient";
    case design_objective::assign:
      return "assign";
  }
  return "unknown";
}

quality_report assess_paired_single(const cmatrix& inverse, const cvector& d,
                                    const std::vector<int>& pairing,
                                    const quality_options& options) {
  if (pairing.empty() || is_identity(pairing)) return assess_single(inverse, d, options);
  require_pairing(pairing, static_cast<int>(inverse.rows()), "pairing");
  const auto [columns, moved] = unpaired(inverse, d, pairing);
  return assess_single(columns, moved, options);
}

quality_report assess_paired_double(const cmatrix& inverse, const cvector& d1, const cvector& d2,
                                    const std::vector<int>& pairing,
                                    const quality_options& options) {
  if (pairing.empty() || is_identity(pairing)) return assess_double(inverse, d1, d2, options);
  require_pairing(pairing, static_cast<int>(inverse.rows()), "pairing");
  const auto [columns, moved1] = unpaired(inverse, d1, pairing);
  const cvector moved2 = unpaired(inverse, d2, pairing).second;
  return assess_double(columns, moved1, moved2, options);
}

namespace {

// The pairing the assignment runs for: given (identity), explicit, or the
// first maximum-product matching.
std::optional<std::vector<int>> assignment_pairing(const cmatrix& inverse,
                                                   const stabilizer_options& o,
                                                   std::string& reason) {
  const int n = static_cast<int>(inverse.rows());
  switch (o.pairing) {
    case pairing_choice::given:
      return identity_pairing(n);
    case pairing_choice::explicit_sigma:
      require_pairing(o.explicit_pairing, n, "explicit_pairing");
      return o.explicit_pairing;
    case pairing_choice::matched: {
      pairing_matches m = matched_pairing(inverse, 1, o.stop);
      if (!m.found()) {
        reason = m.reason;
        return std::nullopt;
      }
      return std::move(m.optima.front());
    }
  }
  return identity_pairing(n);
}

// eig(D·PA) = the spectrum, then verified on A with σ and assessed.
stabilization<designed_single> assign_spectrum(const transform& t, const design_options& options) {
  const cmatrix& a = t.inverse();
  if (options.construction.rate) {
    throw precondition_error("rate", "the assigned spectrum fixes the rate: give no rate");
  }
  if (options.spectrum.size() != a.rows() || !options.spectrum.allFinite() ||
      !(options.spectrum.real().minCoeff() > 0.0)) {
    throw precondition_error("spectrum", "the spectrum must hold " + std::to_string(a.rows()) +
                                             " finite eigenvalues, each with Re > 0");
  }
  std::string reason;
  const std::optional<std::vector<int>> sigma = assignment_pairing(a, options.construction, reason);
  if (!sigma) return no_stabilizer{failure_kind::proved_impossible, reason};
  assignment_options how;
  how.stop = options.construction.stop;
  how.allow_complex_for_real = options.construction.requested_field != field::real_numbers;
  eigenvalue_assignment found = assign_eigenvalues(permuted_rows(a, *sigma), options.spectrum, how);
  if (const auto* none = std::get_if<no_assignment>(&found)) {
    return no_stabilizer{none->kind == assignment_failure::proved_impossible
                             ? failure_kind::proved_impossible
                             : failure_kind::not_found,
                         none->reason};
  }
  designed_single out;
  out.objective = design_objective::assign;
  out.assigned = std::get<assignment>(std::move(found));
  single_stabilizer& s = out.stabilizer;
  s.d = out.assigned->d;
  s.real = is_real(s.d);
  s.pairing = *sigma;
  s.verified = verify_single(a, s.d, s.pairing, how.stop);
  if (!s.verified.stable) {
    return no_stabilizer{failure_kind::not_found,
                         "the assigned D failed the independent eigenvalue check"};
  }
  if (options.assess) {
    out.quality = assess_paired_single(a, s.d, s.pairing, {options.effort_weight, how.stop});
  }
  return out;
}

}  // namespace

stabilization<designed_single> design_single(const transform& t, const design_options& options) {
  require_effort_weight(options.effort_weight);
  if (options.objective == design_objective::assign) return assign_spectrum(t, options);
  stabilizer_options construction = options.construction;
  const std::optional<double> rate = construction.rate;
  // lq and transient start from the unscaled construction and meet the
  // rate themselves (J is not scale-free: scaling afterwards would undo it).
  if (options.objective != design_objective::margin) construction.rate.reset();
  auto built = stabilize_single(t, construction);
  if (auto* failure = std::get_if<no_stabilizer>(&built)) return std::move(*failure);
  designed_single out;
  out.stabilizer = std::move(std::get<single_stabilizer>(built));
  out.objective = options.objective;
  const interrupt& stop = construction.stop;
  if (options.objective != design_objective::margin) {
    objective_options descent;
    descent.effort_weight = options.effort_weight;
    descent.rate = rate;
    descent.max_iterations = options.max_iterations;
    descent.stop = stop;
    single_stabilizer& s = out.stabilizer;
    optimised_gain g = options.objective == design_objective::lq
                           ? minimise_lq(t.inverse(), s.d, s.pairing, descent)
                           : minimise_transient(t.inverse(), s.d, s.pairing, descent);
    s.d = g.d;
    s.real = is_real(s.d);
    s.verified = verify_single(t.inverse(), s.d, s.pairing, stop);
    if (!s.verified.stable) {
      return no_stabilizer{failure_kind::not_found,
                           "the optimised D failed the independent eigenvalue check"};
    }
    out.descent = std::move(g);
  }
  if (options.assess) {
    out.quality = assess_paired_single(t.inverse(), out.stabilizer.d, out.stabilizer.pairing,
                                       {options.effort_weight, stop});
  }
  return out;
}

stabilization<designed_double> design_double(const transform& t, const design_options& options,
                                             std::optional<double> gamma) {
  require_effort_weight(options.effort_weight);
  if (options.objective != design_objective::margin) {
    throw precondition_error("objective", "the " + std::string(to_string(options.objective)) +
                                              " objective is defined for single integrators; "
                                              "a double integrator's D1 uses margin");
  }
  double_options second;
  second.single = options.construction;
  second.gamma = gamma;
  auto built = stabilize_double(t, second);
  if (auto* failure = std::get_if<no_stabilizer>(&built)) return std::move(*failure);
  designed_double out;
  out.stabilizer = std::move(std::get<double_stabilizer>(built));
  const double_stabilizer& s = out.stabilizer;
  if (options.assess) {
    out.quality = assess_paired_double(t.inverse(), s.d1.d, s.d2, s.d1.pairing,
                                       {options.effort_weight, options.construction.stop});
  }
  return out;
}

}  // namespace formation::core
