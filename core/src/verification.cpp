#include "formation/core/verification.hpp"

#include <string>

#include "formation/core/double_integrator.hpp"
#include "formation/core/error.hpp"
#include "formation/core/pairing.hpp"
#include "formation/core/spectrum.hpp"

namespace formation::core {

void require_diagonal(const cmatrix& inverse, const cvector& d, const char* field) {
  require_square(inverse, "inverse");
  require_finite(inverse, "inverse");
  if (d.size() != inverse.rows()) {
    throw precondition_error(field, std::string(field) + " must have " +
                                        std::to_string(inverse.rows()) + " entries, got " +
                                        std::to_string(d.size()));
  }
  require_finite(d, field);
}

std::optional<double> proportionality(const cvector& d1, const cvector& d2) {
  std::optional<complex> ratio;
  for (Eigen::Index i = 0; i < d1.size(); ++i) {
    if (d1(i) == complex(0.0)) {
      if (d2(i) != complex(0.0)) return std::nullopt;
      continue;
    }
    const complex r = d2(i) / d1(i);
    if (!ratio) ratio = r;
    if (std::abs(r - *ratio) > 1e-12 * std::abs(*ratio)) return std::nullopt;
  }
  if (!ratio || std::abs(ratio->imag()) > 1e-12 * std::abs(*ratio)) return std::nullopt;
  return ratio->real();
}

namespace {

// The single-integrator verdict for D and PA (A itself without a pairing).
// eig(K_z) = eig(A·D·P) = eig(PA·D), P·(A·D·P)·P⁻¹ being PA·D: the loop's
// eigenvalues come from a second solve, of PA·D, beside that of D·PA. Both
// are solved in the scaled form of spectrum.hpp; the certificate is of D·PA.
single_verification verify_single_loop(const cvector& d, const cmatrix& pa, const interrupt& stop) {
  single_verification out;
  stop.check("the stabilizer verification");
  spectrum_summary s = summarize(eigenvalues_of_scaled_rows(d, pa));
  out.eigenvalues = std::move(s.eigenvalues);
  out.min_real_part = s.min_real_part;
  out.eigenvalue_ratio = s.eigenvalue_ratio;
  out.stable = out.min_real_part > stability_threshold(out.eigenvalues);
  stop.check("the stabilizer verification");
  out.closed_loop_eigenvalues = -eigenvalues_of_scaled_columns(pa, d);
  stop.check("the stabilizer verification");
  if (out.stable) out.certificate = certify_right_half_plane(d.asDiagonal() * pa);
  return out;
}

// The double-integrator verdict from σ's matrix D₁·PA and the 2n×2n loop.
double_verification verify_double_loop(const cmatrix& pa, const cmatrix& closed_loop,
                                       const cvector& d1, const cvector& d2,
                                       const interrupt& stop) {
  double_verification out;
  stop.check("the stabilizer verification");
  out.eigenvalues = eigenvalues_of_scaled_rows(d1, pa);
  out.min_real_part = out.eigenvalues.real().minCoeff();
  stop.check("the stabilizer verification");
  out.closed_loop_eigenvalues = eigenvalues(closed_loop);
  stop.check("the stabilizer verification");
  const double max_real = out.closed_loop_eigenvalues.real().maxCoeff();
  out.decay_rate = -max_real;
  out.stable = -max_real > stability_threshold(out.closed_loop_eigenvalues);
  if (out.stable) out.certificate = certify_right_half_plane(-closed_loop);
  if (const auto gamma = proportionality(d1, d2)) {
    out.gamma = *gamma;
    out.gamma_min = gamma_min(out.eigenvalues);
  }
  return out;
}

}  // namespace

cvector paired_eigenvalues(const cmatrix& inverse, const cvector& d,
                           const std::vector<int>& pairing) {
  require_diagonal(inverse, d, "d");
  if (pairing.empty()) return eigenvalues_of_scaled_rows(d, inverse);
  require_pairing(pairing, static_cast<int>(inverse.rows()), "pairing");
  return eigenvalues_of_scaled_rows(d, permuted_rows(inverse, pairing));
}

single_verification verify_single(const cmatrix& inverse, const cvector& d, const interrupt& stop) {
  require_diagonal(inverse, d, "d");
  return verify_single_loop(d, inverse, stop);
}

double_verification verify_double(const cmatrix& inverse, const cvector& d1, const cvector& d2,
                                  const interrupt& stop) {
  require_diagonal(inverse, d1, "d1");
  require_diagonal(inverse, d2, "d2");
  return verify_double_loop(inverse, double_integrator_closed_loop(inverse, d1, d2), d1, d2, stop);
}

single_verification verify_single(const cmatrix& inverse, const cvector& d,
                                  const std::vector<int>& pairing, const interrupt& stop) {
  if (pairing.empty()) return verify_single(inverse, d, stop);
  require_diagonal(inverse, d, "d");
  require_pairing(pairing, static_cast<int>(inverse.rows()), "pairing");
  return verify_single_loop(d, permuted_rows(inverse, pairing), stop);
}

double_verification verify_double(const cmatrix& inverse, const cvector& d1, const cvector& d2,
                                  const std::vector<int>& pairing, const interrupt& stop) {
  if (pairing.empty()) return verify_double(inverse, d1, d2, stop);
  require_diagonal(inverse, d1, "d1");
  require_diagonal(inverse, d2, "d2");
  require_pairing(pairing, static_cast<int>(inverse.rows()), "pairing");
  return verify_double_loop(permuted_rows(inverse, pairing),
                            double_integrator_closed_loop(inverse, d1, d2, pairing), d1, d2, stop);
}

}  // namespace formation::core
