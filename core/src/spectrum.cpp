#include "formation/core/spectrum.hpp"

#include <cmath>
#include <limits>
#include <utility>

#include "eigen_kernels.hpp"

namespace formation::core {

cvector eigenvalues(const rmatrix& m) { return detail::kernels<double>::eigenvalues(m); }

cvector eigenvalues(const cmatrix& m) {
  if (is_real(m)) return eigenvalues(rmatrix(m.real()));
  return detail::kernels<complex>::eigenvalues(m);
}

cvector eigenvalues_of_scaled_rows(const cvector& d, const cmatrix& a) {
  rvector root;
  cvector signed_root;
  detail::split_scaling(d, root, signed_root);
  return eigenvalues(cmatrix(signed_root.asDiagonal() * a * root.asDiagonal()));
}

cvector eigenvalues_of_scaled_columns(const cmatrix& a, const cvector& d) {
  rvector root;
  cvector signed_root;
  detail::split_scaling(d, root, signed_root);
  return eigenvalues(cmatrix(root.asDiagonal() * a * signed_root.asDiagonal()));
}

double eigenvalue_ratio(const cvector& eigenvalues) {
  if (eigenvalues.size() == 0) return -std::numeric_limits<double>::infinity();
  const double largest = eigenvalues.cwiseAbs().maxCoeff();
  if (largest == 0.0) return -std::numeric_limits<double>::infinity();
  return eigenvalues.real().minCoeff() / largest;
}

spectrum_summary summarize(cvector eigenvalues) {
  spectrum_summary s;
  if (eigenvalues.size() > 0) {
    s.min_real_part = eigenvalues.real().minCoeff();
    s.max_modulus = eigenvalues.cwiseAbs().maxCoeff();
  }
  s.eigenvalue_ratio = eigenvalue_ratio(eigenvalues);
  s.eigenvalues = std::move(eigenvalues);
  return s;
}

double stability_threshold(const cvector& eigenvalues) {
  if (eigenvalues.size() == 0) return 0.0;
  const double n = static_cast<double>(eigenvalues.size());
  return 4.0 * n * std::numeric_limits<double>::epsilon() * eigenvalues.cwiseAbs().maxCoeff();
}

}  // namespace formation::core
