#include "formation/core/verification.hpp"

#include <string>

#include "formation/core/double_integrator.hpp"
#include "formation/core/error.hpp"
#include "formation/core/pairing.hpp"
#include "formation/core/spectrum.hpp"

namespace formation::core {
namespace {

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

}  // namespace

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

single_verification verify_single(const cmatrix& inverse, const cvector& d, const interrupt& stop) {
  require_diagonal(inverse, d, "d");
  single_verification out;
  stop.check("the stabilizer verification");
  spectrum_summary s = summarize(eigenvalues(cmatrix(d.asDiagonal() * inverse)));
  out.eigenvalues = std::move(s.eigenvalues);
  out.min_real_part = s.min_real_part;
  out.margin = s.margin;
  out.stable = out.min_real_part > stability_threshold(out.eigenvalues);
  // −K_z = −Φ⁻¹D is similar to −DΦ⁻¹ but a different matrix: computing its
  // spectrum separately cross-checks the one above.
  stop.check("the stabilizer verification");
  out.closed_loop_eigenvalues = eigenvalues(cmatrix(-(inverse * d.asDiagonal())));
  stop.check("the stabilizer verification");
  if (out.stable) out.certificate = certify_right_half_plane(d.asDiagonal() * inverse);
  return out;
}

double_verification verify_double(const cmatrix& inverse, const cvector& d1, const cvector& d2,
                                  const interrupt& stop) {
  require_diagonal(inverse, d1, "d1");
  require_diagonal(inverse, d2, "d2");
  double_verification out;
  stop.check("the stabilizer verification");
  out.eigenvalues = eigenvalues(cmatrix(d1.asDiagonal() * inverse));
  out.min_real_part = out.eigenvalues.real().minCoeff();
  const cmatrix closed_loop = double_integrator_closed_loop(inverse, d1, d2);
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

single_verification verify_single(const cmatrix& inverse, const cvector& d,
                                  const std::vector<int>& pairing, const interrupt& stop) {
  if (pairing.empty()) return verify_single(inverse, d, stop);
  require_diagonal(inverse, d, "d");
  require_pairing(pairing, static_cast<int>(inverse.rows()), "pairing");
  const cmatrix dpa = d.asDiagonal() * permuted_rows(inverse, pairing);  // D·PA
  single_verification out;
  stop.check("the stabilizer verification");
  spectrum_summary s = summarize(eigenvalues(dpa));
  out.eigenvalues = std::move(s.eigenvalues);
  out.min_real_part = s.min_real_part;
  out.margin = s.margin;
  out.stable = out.min_real_part > stability_threshold(out.eigenvalues);
  // −K_z = −A·D·P: similar to −D·PA (eig(XY) = eig(YX)), a different matrix.
  stop.check("the stabilizer verification");
  out.closed_loop_eigenvalues = eigenvalues(cmatrix(-paired_gain(inverse, d, pairing)));
  stop.check("the stabilizer verification");
  if (out.stable) out.certificate = certify_right_half_plane(dpa);
  return out;
}

double_verification verify_double(const cmatrix& inverse, const cvector& d1, const cvector& d2,
                                  const std::vector<int>& pairing, const interrupt& stop) {
  if (pairing.empty()) return verify_double(inverse, d1, d2, stop);
  require_diagonal(inverse, d1, "d1");
  require_diagonal(inverse, d2, "d2");
  require_pairing(pairing, static_cast<int>(inverse.rows()), "pairing");
  double_verification out;
  stop.check("the stabilizer verification");
  out.eigenvalues = eigenvalues(cmatrix(d1.asDiagonal() * permuted_rows(inverse, pairing)));
  out.min_real_part = out.eigenvalues.real().minCoeff();
  const cmatrix closed_loop = double_integrator_closed_loop(inverse, d1, d2, pairing);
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

}  // namespace formation::core
