#include "design_report.hpp"

#include <charconv>
#include <cmath>
#include <string_view>
#include <system_error>

#include "formation/core/error.hpp"
#include "formation/core/pairing.hpp"
#include "number_format.hpp"

namespace formation::cli {
namespace {

namespace fc = formation::core;

// "s0,s1,…" as integers; precondition_error("pairing/k") for an entry that
// is not one. Whether it is a permutation is the core's check.
std::vector<int> parse_sigma(const std::string& text, int n) {
  std::vector<int> sigma;
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t end = std::min(text.find(',', start), text.size());
    const std::string_view entry(text.data() + start, end - start);
    int value = 0;
    const auto [last, ec] = std::from_chars(entry.data(), entry.data() + entry.size(), value);
    if (entry.empty() || ec != std::errc{} || last != entry.data() + entry.size()) {
      throw fc::precondition_error("pairing/" + std::to_string(sigma.size()),
                                   "'" + std::string(entry) +
                                       "' is not an agent index (pairing is given, matched or "
                                       "a permutation s0,s1,... of 0.." +
                                       std::to_string(n - 1) + ")");
    }
    sigma.push_back(value);
    start = end + 1;
  }
  fc::require_pairing(sigma, n, "pairing");
  return sigma;
}

void print_optional(std::ostream& out, const char* label, const std::optional<double>& value,
                    const std::string& reason) {
  out << "  " << label << ": ";
  if (value) {
    out << format_real(*value) << '\n';
  } else {
    out << "none (" << reason << ")\n";
  }
}

}  // namespace

void read_pairing(const std::string& text, int n, fc::stabilizer_options& options) {
  options.explicit_pairing.clear();
  if (text == "given") {
    options.pairing = fc::pairing_choice::given;
  } else if (text == "matched") {
    options.pairing = fc::pairing_choice::matched;
  } else {
    options.pairing = fc::pairing_choice::explicit_sigma;
    options.explicit_pairing = parse_sigma(text, n);
  }
}

std::vector<int> pairing_for_verification(const std::string& text, int n) {
  if (text == "given") return {};
  if (text == "matched") {
    throw fc::precondition_error("pairing",
                                 "with --verify the pairing is given or an explicit s0,s1,...: "
                                 "matched is found when D is computed");
  }
  std::vector<int> sigma = parse_sigma(text, n);
  return fc::is_identity(sigma) ? std::vector<int>{} : sigma;
}

fc::design_objective parse_objective(const std::string& name) {
  for (const auto objective : {fc::design_objective::margin, fc::design_objective::lq,
                               fc::design_objective::transient, fc::design_objective::assign}) {
    if (name == fc::to_string(objective)) return objective;
  }
  throw fc::precondition_error("objective",
                               "'" + name + "' is not margin, lq, transient or assign");
}

void print_pairing(std::ostream& out, const std::vector<int>& sigma, int n) {
  out << "  pairing σ (coordinate k driven by agent σ[k]):";
  for (const int agent : sigma.empty() ? fc::identity_pairing(n) : sigma) out << ' ' << agent;
  out << (fc::is_identity(sigma) ? "  (given)\n" : "\n");
}

void print_design(std::ostream& out, const fc::designed_single& design) {
  out << "  objective: " << fc::to_string(design.objective) << '\n';
  if (design.descent) {
    const fc::optimised_gain& g = *design.descent;
    out << "  descent: " << format_real(g.objective_start) << " at the construction's D, "
        << format_real(g.objective_scaled) << " at its best scaling, " << format_real(g.objective)
        << " after " << g.iterations << " steps (" << g.stopped_because << ")\n";
  }
  if (design.assigned) {
    const fc::assignment& a = *design.assigned;
    out << "  assignment: residual " << format_real(a.residual) << ", eigenvector condition number "
        << format_real(a.condition) << ", " << a.solutions_found << " solutions from "
        << a.starts_tried << " starts\n";
  }
}

void print_quality(std::ostream& out, const std::string& title, const fc::quality_report& q) {
  out << '\n' << title << '\n';
  out << "  decay rate: " << format_real(q.decay_rate)
      << " (certified: " << format_real(q.certified_decay_rate) << ")\n";
  out << "  transient peak max ‖e(t)‖/‖e(0)‖: [" << format_real(q.peak.lower) << ", "
      << format_real(q.peak.upper) << "] at t = " << format_real(q.peak.time) << " (a-priori bound "
      << format_real(q.peak.bound) << ")\n";
  out << "  LQ cost J: " << format_real(q.lq_cost) << " (unstructured optimum "
      << format_real(q.lq_optimum) << ", ratio " << format_real(q.lq_ratio) << ")\n";
  out << "  stability radius: " << format_real(q.stability_radius) << " (relative "
      << format_real(q.relative_stability_radius) << ")\n";
  print_optional(out, "delay margin", q.delay_margin, q.delay_margin_reason);
  print_optional(out, "sampling limit", q.sampling_limit, q.sampling_limit_reason);
  out << "  gain norm ‖K‖₂: " << format_real(q.gain_norm)
      << ", gain spread max|d|/min|d|: " << format_real(q.gain_spread) << '\n';
}

}  // namespace formation::cli
