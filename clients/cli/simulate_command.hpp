#pragma once
// formation-cli --simulate: run the closed loop with the D just found (or the
// caller's --verify D) and print the summary. Wall time is taken
// here, in the client: the core has no clocks.
#include <optional>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include "formation/core/linalg.hpp"
#include "formation/core/transform.hpp"

namespace formation::cli {

struct simulate_request {
  double duration = 0.0;
  double sample_interval = 0.1;
  std::string formation = "polygon";  // polygon | paper
  double side = 2.0;
  std::optional<std::pair<double, double>> avoidance;  // R, r
  std::string domain = "z";                            // z | xi
  double tolerance = 1e-8;
  std::string start = "random";  // random | line | antipodes
  unsigned seed = 1;
};

// Exit code 0: the run completed without a collision; 1 otherwise.
// Bad requests throw formation::core::precondition_error. `pairing` is σ
// (coordinate k driven by agent σ[k]; empty for the identity).
int run_simulation(std::ostream& out, const core::transform& phi, const core::cvector& d,
                   const std::optional<core::cvector>& d2, const std::vector<int>& pairing,
                   const simulate_request& request);

}  // namespace formation::cli
