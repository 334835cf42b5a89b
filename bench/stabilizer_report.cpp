// The quality of the stabilizers per pairing and objective, as a table:
// for Jacobi n = 6, 20, 40, 100, the paper's Φ and random real and complex
// Gaussian n = 20, the LQ ratio J/J_opt (r = 1), the guaranteed transient
// peak max_t ‖e^{−Kt}‖₂ (upper end), the decay rate (rate 1 asked where the
// objective takes one), the stability radius relative to ‖K‖₂, and the
// time the design took. The transient objective costs seconds from n = 20
// and runs up to n = 20 only; n = 100 runs the margin objective only.
// docs/stabilizers.md shows its output. Built into tools/ (the smoke run
// of scripts/test.sh runs bench/'s Google Benchmark programs only).
#include <chrono>
#include <complex>
#include <cstdio>
#include <random>
#include <string>
#include <variant>
#include <vector>

#include "formation/core/stabilizer_design.hpp"
#include "formation/core/transform.hpp"

namespace fc = formation::core;

namespace {

struct case_spec {
  std::string name;
  fc::transform t;
};

fc::transform gaussian(int n, std::uint64_t seed, bool complex_entries) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  fc::cmatrix phi(n, n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      phi(i, j) =
          complex_entries ? fc::complex(normal(rng), normal(rng)) : fc::complex(normal(rng));
    }
  }
  return fc::transform::from_matrix(phi);
}

void row(const case_spec& c, const char* pairing_name, fc::pairing_choice pairing,
         fc::design_objective objective) {
  fc::design_options options;
  options.construction.pairing = pairing;
  options.construction.rate = 1.0;
  options.objective = objective;
  const auto begin = std::chrono::steady_clock::now();
  const auto result = fc::design_single(c.t, options);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  std::printf("| %s | %s | %s | ", c.name.c_str(), pairing_name,
              std::string(fc::to_string(objective)).c_str());
  if (const auto* none = std::get_if<fc::no_stabilizer>(&result)) {
    std::printf("not found: %s | | | | %.3f |\n", none->reason.c_str(), seconds);
    return;
  }
  const fc::quality_report& q = std::get<fc::designed_single>(result).quality;
  std::printf("%.3g | %.3g | %.3g | %.3g | %.3f |\n", q.lq_ratio, q.peak.upper, q.decay_rate,
              q.relative_stability_radius, seconds);
}

}  // namespace

int main() {
  const std::vector<case_spec> cases = {{"Jacobi 6", fc::transform::jacobi(6)},
                                        {"paper's Φ", fc::transform::paper_hexagon()},
                                        {"Jacobi 20", fc::transform::jacobi(20)},
                                        {"Gaussian 20", gaussian(20, 20240601U, false)},
                                        {"complex Gaussian 20", gaussian(20, 20240601U, true)},
                                        {"Jacobi 40", fc::transform::jacobi(40)},
                                        {"Jacobi 100", fc::transform::jacobi(100)}};
  std::printf(
      "| transform | pairing | objective | J/J_opt | peak | decay | radius/‖K‖ | seconds |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  for (const case_spec& c : cases) {
    const int n = c.t.size();
    for (const auto& [name, pairing] : {std::pair{"given", fc::pairing_choice::given},
                                        std::pair{"matched", fc::pairing_choice::matched}}) {
      row(c, name, pairing, fc::design_objective::margin);
      if (n <= 40) row(c, name, pairing, fc::design_objective::lq);
      if (n <= 20) row(c, name, pairing, fc::design_objective::transient);
    }
  }
}
