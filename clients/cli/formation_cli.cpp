// formation-cli: analyse a centroid-based transform Φ and find (or verify) a
// diagonal stabilizing matrix D for the single or double integrator
// (docs/mathematics.md §1–3). A thin client of formation::core: parse, call, print.
//
// Exit codes: 0 a stable result was found / the given D is stable,
//             1 no stabilizer (proved impossible, not found, γ too small) or
//               the given D is unstable,
//             2 bad input (the message and the offending field go to stderr),
//             3 internal error.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <exception>
#include <iostream>
#include <optional>
#include <ostream>
#include <string>
#include <string_view>
#include <system_error>
#include <variant>
#include <vector>

#include "design_report.hpp"
#include "formation/core/double_integrator.hpp"
#include "formation/core/error.hpp"
#include "formation/core/linalg.hpp"
#include "formation/core/pairing.hpp"
#include "formation/core/potential.hpp"
#include "formation/core/spectrum.hpp"
#include "formation/core/stabilizer.hpp"
#include "formation/core/stabilizer_design.hpp"
#include "formation/core/transform.hpp"
#include "formation/core/transform_analysis.hpp"
#include "formation/core/verification.hpp"
#include "number_format.hpp"
#include "simulate_command.hpp"

namespace {

namespace fc = formation::core;

constexpr int exit_stable = 0;
constexpr int exit_unstable = 1;
constexpr int exit_bad_input = 2;
constexpr int exit_internal_error = 3;

// ---------------------------------------------------------------------------
// Command line

struct cli_options {
  int jacobi = 6;
  std::string masses;
  bool paper = false;
  std::string matrix;
  std::string dynamics = "single";
  std::string field = "auto";
  double rate = 0.0;
  double gamma = 0.0;
  std::string verify;
  bool last_agent_first = false;
  bool no_polish = false;
  std::string pairing = "given";
  std::string objective = "margin";
  std::string spectrum;
  double effort_weight = 1.0;
  bool no_report = false;
  formation::cli::simulate_request simulation;
  std::string avoidance;

  // Which options were given on the command line.
  bool has_jacobi = false;
  bool has_masses = false;
  bool has_matrix = false;
  bool has_rate = false;
  bool has_gamma = false;
  bool has_verify = false;
  bool has_simulate = false;
  bool has_avoidance = false;
  bool has_spectrum = false;
  bool has_effort_weight = false;
};

struct cli_definition {
  CLI::Option* jacobi = nullptr;
  CLI::Option* masses = nullptr;
  CLI::Option* matrix = nullptr;
  CLI::Option* rate = nullptr;
  CLI::Option* gamma = nullptr;
  CLI::Option* verify = nullptr;
  CLI::Option* simulate = nullptr;
  CLI::Option* avoidance = nullptr;
  CLI::Option* spectrum = nullptr;
  CLI::Option* effort_weight = nullptr;
};

void define_simulation_options(CLI::App& app, cli_options& o, cli_definition& def) {
  auto& r = o.simulation;
  def.simulate = app.add_option("--simulate", r.duration,
                                "simulate the closed loop with the D found (or given) for T "
                                "seconds and print the summary")
                     ->type_name("T")
                     ->group("Simulation");
  app.add_option("--sample-interval", r.sample_interval, "sample interval (default 0.1 s)")
      ->group("Simulation");
  app.add_option("--formation", r.formation,
                 "desired formation: polygon (regular, side --side; default) or paper "
                 "(the paper's hexagon, c(t) = t + i sin t)")
      ->check(CLI::IsMember({"polygon", "paper"}))
      ->group("Simulation");
  app.add_option("--side", r.side, "side of the formation (default 2)")->group("Simulation");
  def.avoidance = app.add_option("--avoidance", o.avoidance,
                                 "collision avoidance with detection radius R and avoidance "
                                 "radius r < R")
                      ->type_name("R,r")
                      ->group("Simulation");
  app.add_option("--domain", r.domain, "integrate in z (default) or xi")
      ->check(CLI::IsMember({"z", "xi"}))
      ->group("Simulation");
  app.add_option("--tolerance", r.tolerance, "Dormand–Prince tolerance (default 1e-8)")
      ->group("Simulation");
  app.add_option("--start", r.start,
                 "initial positions: random (seeded, default), line, or antipodes (each "
                 "agent opposite its goal)")
      ->check(CLI::IsMember({"random", "line", "antipodes"}))
      ->group("Simulation");
  app.add_option("--seed", r.seed, "seed of the random start (default 1)")->group("Simulation");
}

void define_design_options(CLI::App& app, cli_options& o, cli_definition& def) {
  app.add_option("--pairing", o.pairing,
                 "which agent drives each transformed coordinate: given (k by agent k, the "
                 "paper's law; default), matched (a maximum-product matching of |Φ⁻¹|) or "
                 "s0,s1,... (coordinate k by agent s_k)")
      ->group("Design");
  app.add_option("--objective", o.objective,
                 "margin (the eigenvalue ratio; default), lq (the LQ cost), transient (the "
                 "transient peak) or assign (the eigenvalues of --spectrum)")
      ->check(CLI::IsMember({"margin", "lq", "transient", "assign"}))
      ->group("Design");
  def.spectrum = app.add_option("--spectrum", o.spectrum,
                                "with --objective assign: the n eigenvalues wanted, Re > 0")
                     ->type_name("L1,L2,...")
                     ->group("Design");
  def.effort_weight =
      app.add_option("--effort-weight", o.effort_weight,
                     "r of the LQ cost ∫‖e‖² + r‖u‖² dt (objective and report; default 1)")
          ->type_name("r")
          ->group("Design");
  app.add_flag("--no-report", o.no_report, "skip the quality report of the D")->group("Design");
}

cli_definition define_options(CLI::App& app, cli_options& o) {
  cli_definition def;
  def.jacobi =
      app.add_option("--jacobi", o.jacobi, "Jacobi transform with N agents (the default, N = 6)")
          ->type_name("N");
  def.masses =
      app.add_option("--masses", o.masses, "Jacobi masses (> 0; N defaults to their count)")
          ->type_name("M1,M2,...");
  auto* paper = app.add_flag("--paper", o.paper, "the 6-agent transform of the paper's eq (phi)");
  def.matrix = app.add_option("--matrix", o.matrix,
                              "any transform Φ, rows separated by ';', entries by ',' "
                              "(e.g. \"2,1;1,3\"; complex entries as a+bi)")
                   ->type_name("\"A,B;C,D\"");
  app.add_option("--dynamics", o.dynamics, "single (default) or double integrator")
      ->check(CLI::IsMember({"single", "double"}));
  auto* field = app.add_option("--field", o.field,
                               "field of D: auto (default: real when Φ is real), real, complex")
                    ->check(CLI::IsMember({"auto", "real", "complex"}));
  def.rate = app.add_option("--rate", o.rate, "scale D so that min Re λ(DΦ⁻¹) = R (R > 0)")
                 ->type_name("R");
  def.gamma = app.add_option("--gamma", o.gamma,
                             "double integrator: D2 = G·D1 (default: 2·max(γ_min, 1/√min|σ|))")
                  ->type_name("G");
  def.verify = app.add_option("--verify", o.verify,
                              "verify the caller's D = diag(d1,d2,...) instead of computing "
                              "one (entries real, or complex as a+bi)")
                   ->type_name("D1,D2,...");

  app.add_flag("--no-polish", o.no_polish,
               "skip the polish of the eigenvalue ratio (it maximises ρ by clustering "
               "eigenvalues, which "
               "slows the transient; see README)");
  auto* chain = app.add_flag("--last-agent-first", o.last_agent_first,
                             "Jacobi chain order n−1, 0, 1, …, n−2 (each Jacobi coordinate "
                             "driven by the agent it introduces; see README)");
  define_design_options(app, o, def);
  define_simulation_options(app, o, def);

  chain->excludes(paper)->excludes(def.matrix);
  def.jacobi->excludes(paper)->excludes(def.matrix);
  def.masses->excludes(paper)->excludes(def.matrix);
  paper->excludes(def.matrix);
  def.verify->excludes(def.rate)->excludes(field);

  app.footer(
      "Examples:\n"
      "  formation-cli                              # Jacobi n = 6, single integrator\n"
      "  formation-cli --paper --dynamics double --gamma 3\n"
      "  formation-cli --matrix \"2,1;1,3\" --rate 1\n"
      "  formation-cli --jacobi 3 --verify=-1,2,1\n"
      "  formation-cli --paper --rate 1 --simulate 20 --formation paper --avoidance 1,0.4 "
      "--start line\n"
      "Exit codes: 0 stable (and with --simulate: the run completed without a collision),\n"
      "1 no stabilizer / unstable / the run diverged, hit the step limit or collided,\n"
      "2 bad input.");
  return def;
}

void record_presence(const cli_definition& def, cli_options& o) {
  o.has_jacobi = def.jacobi->count() > 0;
  o.has_masses = def.masses->count() > 0;
  o.has_matrix = def.matrix->count() > 0;
  o.has_rate = def.rate->count() > 0;
  o.has_gamma = def.gamma->count() > 0;
  o.has_verify = def.verify->count() > 0;
  o.has_simulate = def.simulate->count() > 0;
  o.has_avoidance = def.avoidance->count() > 0;
  o.has_spectrum = def.spectrum->count() > 0;
  o.has_effort_weight = def.effort_weight->count() > 0;
}

// ---------------------------------------------------------------------------
// Parsing numbers and lists. Errors are precondition_errors naming the field
// as a '/'-separated path, the same convention as the core's.

std::string_view trim(std::string_view s) {
  const auto is_space = [](char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; };
  while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
  return s;
}

std::optional<double> parse_double(std::string_view s) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return std::nullopt;
  double value = 0.0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  if (ec != std::errc{} || end != s.data() + s.size()) return std::nullopt;
  return value;
}

// A coefficient of i: "", "+" and "-" stand for 1, 1 and -1.
std::optional<double> parse_imaginary_coefficient(std::string_view s) {
  if (s.empty() || s == "+") return 1.0;
  if (s == "-") return -1.0;
  return parse_double(s);
}

// "1.5", "-2e-3", "2i", "-i", "1-2.5i", "-1.414-1.414i".
std::optional<fc::complex> parse_complex(std::string_view s) {
  s = trim(s);
  if (s.empty()) return std::nullopt;
  if (s.back() != 'i' && s.back() != 'j') {
    const auto re = parse_double(s);
    return re ? std::optional<fc::complex>(fc::complex(*re, 0.0)) : std::nullopt;
  }
  s.remove_suffix(1);
  // The sign that starts the imaginary part: the last '+'/'-' not at the
  // start and not inside an exponent.
  std::size_t split = std::string_view::npos;
  for (std::size_t k = s.size(); k-- > 1;) {
    if ((s[k] == '+' || s[k] == '-') && s[k - 1] != 'e' && s[k - 1] != 'E') {
      split = k;
      break;
    }
  }
  if (split == std::string_view::npos) {
    const auto im = parse_imaginary_coefficient(s);
    return im ? std::optional<fc::complex>(fc::complex(0.0, *im)) : std::nullopt;
  }
  const auto re = parse_double(s.substr(0, split));
  const auto im = parse_imaginary_coefficient(s.substr(split));
  if (!re || !im) return std::nullopt;
  return fc::complex(*re, *im);
}

std::vector<std::string_view> split(std::string_view s, char separator) {
  std::vector<std::string_view> parts;
  std::size_t start = 0;
  while (true) {
    const auto end = s.find(separator, start);
    parts.push_back(s.substr(start, end == std::string_view::npos ? end : end - start));
    if (end == std::string_view::npos) break;
    start = end + 1;
  }
  return parts;
}

std::string path(std::string_view field, std::size_t index) {
  return std::string(field) + "/" + std::to_string(index);
}

fc::complex parse_entry(std::string_view text, const std::string& field) {
  const auto value = parse_complex(text);
  if (!value) {
    throw fc::precondition_error(
        field, "'" + std::string(trim(text)) + "' is not a number (expected a, bi or a+bi)");
  }
  if (!std::isfinite(value->real()) || !std::isfinite(value->imag())) {
    throw fc::precondition_error(field, "'" + std::string(trim(text)) + "' is not finite");
  }
  return *value;
}

fc::cvector parse_complex_list(std::string_view text, std::string_view field) {
  const auto parts = split(text, ',');
  fc::cvector v(static_cast<Eigen::Index>(parts.size()));
  for (std::size_t k = 0; k < parts.size(); ++k) {
    v(static_cast<Eigen::Index>(k)) = parse_entry(parts[k], path(field, k));
  }
  return v;
}

std::vector<double> parse_real_list(std::string_view text, std::string_view field) {
  const auto parts = split(text, ',');
  std::vector<double> values;
  values.reserve(parts.size());
  for (std::size_t k = 0; k < parts.size(); ++k) {
    const auto value = parse_entry(parts[k], path(field, k));
    if (value.imag() != 0.0) {
      throw fc::precondition_error(path(field, k), "must be real");
    }
    values.push_back(value.real());
  }
  return values;
}

// "a,b;c,d": rows separated by ';', entries by ','.
fc::cmatrix parse_matrix(std::string_view text) {
  const auto rows = split(text, ';');
  std::vector<fc::cvector> parsed;
  parsed.reserve(rows.size());
  for (std::size_t r = 0; r < rows.size(); ++r) {
    parsed.push_back(parse_complex_list(rows[r], path("matrix", r)));
    if (parsed.back().size() != parsed.front().size()) {
      throw fc::precondition_error(path("matrix", r), "row has " +
                                                          std::to_string(parsed.back().size()) +
                                                          " entries, the first row has " +
                                                          std::to_string(parsed.front().size()));
    }
  }
  fc::cmatrix m(static_cast<Eigen::Index>(parsed.size()), parsed.front().size());
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    m.row(r) = parsed[static_cast<std::size_t>(r)].transpose();
  }
  return m;
}

// ---------------------------------------------------------------------------
// Building the request

fc::transform make_transform(const cli_options& o) {
  if (o.paper) return fc::transform::paper_hexagon();
  if (o.has_matrix) return fc::transform::from_matrix(parse_matrix(o.matrix));
  std::vector<double> masses;
  if (o.has_masses) masses = parse_real_list(o.masses, "masses");
  int n = o.jacobi;
  if (o.has_masses && !o.has_jacobi) n = static_cast<int>(masses.size());
  if (o.has_masses && static_cast<std::size_t>(std::max(n, 0)) != masses.size()) {
    throw fc::precondition_error("masses", "expected " + std::to_string(n) + " masses, got " +
                                               std::to_string(masses.size()));
  }
  return fc::transform::jacobi(
      n, masses, o.last_agent_first ? fc::transform::last_agent_first(n) : std::vector<int>{});
}

fc::field parse_field(const std::string& name) {
  if (name == "real") return fc::field::real_numbers;
  if (name == "complex") return fc::field::complex_numbers;
  return fc::field::automatic;
}

void check_positive(double value, const char* field) {
  if (!std::isfinite(value) || value <= 0.0) {
    throw fc::precondition_error(field, "must be positive and finite");
  }
}

fc::design_options make_design_options(const cli_options& o, const fc::transform& t) {
  fc::design_options options;
  options.construction.requested_field = parse_field(o.field);
  if (o.has_rate) options.construction.rate = o.rate;
  options.construction.polish = !o.no_polish;
  formation::cli::read_pairing(o.pairing, t.size(), options.construction);
  options.objective = formation::cli::parse_objective(o.objective);
  options.effort_weight = o.effort_weight;
  if (o.has_spectrum) options.spectrum = parse_complex_list(o.spectrum, "spectrum");
  options.assess = !o.no_report;
  return options;
}

bool is_double(const cli_options& o) { return o.dynamics == "double"; }

void check_combinations(const cli_options& o) {
  if (o.has_rate) check_positive(o.rate, "rate");
  if (o.has_simulate) {
    check_positive(o.simulation.duration, "simulate");
    check_positive(o.simulation.sample_interval, "sample_interval");
    check_positive(o.simulation.tolerance, "tolerance");
  }
  if (o.has_gamma && !is_double(o)) {
    throw fc::precondition_error("gamma", "only meaningful with --dynamics double");
  }
  if (o.has_gamma && !std::isfinite(o.gamma)) {
    throw fc::precondition_error("gamma", "must be finite");
  }
  if (o.has_effort_weight) check_positive(o.effort_weight, "effort_weight");
  if (o.has_spectrum != (o.objective == "assign")) {
    throw fc::precondition_error(o.has_spectrum ? "spectrum" : "objective",
                                 "--objective assign and --spectrum go together");
  }
  if (o.has_verify && o.objective != "margin") {
    throw fc::precondition_error("objective", "an objective designs D: not with --verify");
  }
  if (is_double(o) && o.objective != "margin") {
    throw fc::precondition_error("objective", "a double integrator's D1 is designed for margin");
  }
}

// ---------------------------------------------------------------------------
// Formatting

using formation::cli::format_real;

std::string format_complex(fc::complex z) {
  const double re = z.real() == 0.0 ? 0.0 : z.real();
  const double im = z.imag() == 0.0 ? 0.0 : z.imag();
  char buffer[96];
  std::snprintf(buffer, sizeof buffer, "%.6g%+.6gi", re, im);
  return buffer;
}

const char* yes_no(bool b) { return b ? "yes" : "no"; }

std::string_view kind_name(fc::transform_kind kind) {
  switch (kind) {
    case fc::transform_kind::jacobi:
      return "jacobi";
    case fc::transform_kind::paper_hexagon:
      return "paper_hexagon";
    case fc::transform_kind::matrix:
      return "matrix";
  }
  return "unknown";
}

std::string format_indices(const std::vector<int>& indices) {
  std::string s;
  for (const int i : indices) {
    if (!s.empty()) s += ' ';
    s += std::to_string(i);
  }
  return s;
}

// Eigenvalues in ascending order of real part (then imaginary part).
fc::cvector sorted(fc::cvector v) {
  std::sort(v.data(), v.data() + v.size(), [](const fc::complex& a, const fc::complex& b) {
    return a.real() != b.real() ? a.real() < b.real() : a.imag() < b.imag();
  });
  return v;
}

void print_values(std::ostream& out, std::string_view label, const fc::cvector& v,
                  std::string_view entry = "") {
  out << "  " << label << ":\n";
  for (Eigen::Index k = 0; k < v.size(); ++k) {
    out << "    ";
    if (!entry.empty()) out << entry << '[' << k << "] = ";
    out << format_complex(v(k)) << '\n';
  }
}

void print_diagonal(std::ostream& out, std::string_view label, const fc::cvector& d) {
  print_values(out, label, d, "d");
}

void print_eigenvalues(std::ostream& out, std::string_view label, const fc::cvector& v) {
  print_values(out, label, sorted(v));
}

// ---------------------------------------------------------------------------
// Report sections

void print_transform(std::ostream& out, const fc::transform& t) {
  out << "transform\n";
  out << "  n: " << t.size() << '\n';
  out << "  kind: " << kind_name(t.kind());
  if (t.kind() == fc::transform_kind::jacobi) {
    bool unit = true;
    for (const double m : t.masses()) unit = unit && m == 1.0;
    if (unit) {
      out << " (unit masses)";
    } else {
      out << " (masses";
      for (const double m : t.masses()) out << ' ' << format_real(m);
      out << ')';
    }
  }
  out << '\n';
  out << "  real: " << yes_no(t.is_real()) << '\n';
  out << "  condition number: " << format_real(t.condition_number()) << '\n';
}

std::vector<int> vanishing_minors(const fc::transform_analysis& a) {
  std::vector<int> ks;
  for (std::size_t k = 0; k < a.minor_vanishes.size(); ++k) {
    if (a.minor_vanishes[k]) ks.push_back(static_cast<int>(k) + 1);
  }
  return ks;
}

void print_analysis(std::ostream& out, const fc::transform_analysis& a) {
  out << "\nanalysis of A = Φ⁻¹\n";
  out << "  leading principal minors det A_k:\n";
  for (Eigen::Index k = 0; k < a.leading_minors.size(); ++k) {
    const auto index = static_cast<std::size_t>(k);
    const bool vanishes = index < a.minor_vanishes.size() && a.minor_vanishes[index];
    out << "    k = " << (k + 1) << ": " << format_complex(a.leading_minors(k))
        << (vanishes ? "  (vanishes)" : "") << '\n';
  }
  out << "  leading minors vanish: " << yes_no(a.leading_minors_vanish);
  if (a.leading_minors_vanish) out << " (k = " << format_indices(vanishing_minors(a)) << ')';
  out << '\n';
  out << "  nested ordering (indices from 0): ";
  if (a.nested_ordering) {
    out << format_indices(*a.nested_ordering)
        << (a.leading_minors_vanish ? "" : "  (natural order)") << '\n';
  } else {
    out << "none found by the greedy search\n";
  }
  print_eigenvalues(out, "eigenvalues of Φ⁻¹", a.inverse_eigenvalues);
  bool nonzero_diagonal = false;
  for (Eigen::Index i = 0; i < a.inverse.rows(); ++i) {
    nonzero_diagonal = nonzero_diagonal || a.inverse(i, i) != fc::complex(0.0, 0.0);
  }
  out << "  some a_ii != 0 (needed: trace(DΦ⁻¹) = Σ d_i a_ii must have Re > 0): "
      << yes_no(nonzero_diagonal) << '\n';
}

void print_no_stabilizer(std::ostream& out, const fc::no_stabilizer& failure) {
  out << "\nno stabilizer\n";
  out << "  kind: " << fc::to_string(failure.kind) << '\n';
  out << "  reason: " << failure.reason << '\n';
  out << "stable: no\n";
}

void print_certificate(std::ostream& out, const fc::lyapunov_certificate& c) {
  out << "  Lyapunov certificate (P ≻ 0, MᴴP + PM = 2I + E, ‖E‖ < 1): "
      << (c.certified ? "yes" : "no") << " (‖E‖ = " << format_real(c.residual)
      << ", rounding bound " << format_real(c.rounding) << ", ‖P‖ = " << format_real(c.p_norm)
      << ")\n";
}

void print_single_verification(std::ostream& out, const fc::single_verification& v) {
  print_eigenvalues(out, "eigenvalues of DPΦ⁻¹", v.eigenvalues);
  out << "  min Re λ: " << format_real(v.min_real_part) << '\n';
  out << "  eigenvalue ratio ρ = min Re λ / max |λ|: " << format_real(v.eigenvalue_ratio) << '\n';
  if (v.stable) print_certificate(out, v.certificate);
}

void print_single_stabilizer(std::ostream& out, const fc::designed_single& design) {
  const fc::single_stabilizer& s = design.stabilizer;
  out << "\nstabilizer (single integrator: ż_e = −Φ⁻¹DP z_e)\n";
  out << "  field: " << (s.real ? "real" : "complex") << '\n';
  print_diagonal(out, "D = diag(d)", s.d);
  formation::cli::print_pairing(out, s.pairing, static_cast<int>(s.d.size()));
  out << "  ordering: " << format_indices(s.ordering) << '\n';
  formation::cli::print_design(out, design);
  print_single_verification(out, s.verified);
}

void print_double_verification(std::ostream& out, const fc::double_verification& v) {
  print_eigenvalues(out, "eigenvalues σ of D₁Φ⁻¹", v.eigenvalues);
  out << "  min Re σ: " << format_real(v.min_real_part) << '\n';
  print_eigenvalues(out, "closed-loop eigenvalues (2n)", v.closed_loop_eigenvalues);
  out << "  decay rate (−max Re of the closed loop): " << format_real(v.decay_rate) << '\n';
  if (v.stable) print_certificate(out, v.certificate);
}

void print_double_stabilizer(std::ostream& out, const fc::double_stabilizer& s) {
  out << "\nstabilizer (double integrator: z̈_e = −Φ⁻¹D₁P z_e − Φ⁻¹D₂P ż_e, D₂ = γD₁)\n";
  out << "  field: " << (s.d1.real ? "real" : "complex") << '\n';
  print_diagonal(out, "D₁ = diag(d)", s.d1.d);
  formation::cli::print_pairing(out, s.d1.pairing, static_cast<int>(s.d1.d.size()));
  out << "  ordering: " << format_indices(s.d1.ordering) << '\n';
  out << "  eigenvalue ratio ρ of D₁Φ⁻¹: " << format_real(s.d1.verified.eigenvalue_ratio) << '\n';
  out << "  gamma: " << format_real(s.gamma) << '\n';
  out << "  gamma_min: " << format_real(s.gamma_min) << '\n';
  print_diagonal(out, "D₂ = γD₁", s.d2);
  print_double_verification(out, s.verified);
}

// The quality report unless --no-report, then the verdict.
void print_report_and_verdict(std::ostream& out, const cli_options& o,
                              const fc::quality_report& quality, bool stable) {
  if (!o.no_report) {
    const std::string loop = is_double(o) ? "the 2n × 2n loop" : "ė = −K e, K = Φ⁻¹DP";
    formation::cli::print_quality(
        out, "quality report (" + loop + ", r = " + format_real(o.effort_weight) + ")", quality);
  }
  out << "stable: " << yes_no(stable) << '\n';
}

// ---------------------------------------------------------------------------
// Actions

// The gains a stable result leaves for --simulate.
struct found_gains {
  fc::cvector d;
  std::optional<fc::cvector> d2;
  std::vector<int> pairing;  // σ; empty for the identity
};

int stabilize(std::ostream& out, const fc::transform& t, const cli_options& o,
              const fc::design_options& options, std::optional<found_gains>& found) {
  if (!is_double(o)) {
    const auto result = fc::design_single(t, options);
    if (const auto* failure = std::get_if<fc::no_stabilizer>(&result)) {
      print_no_stabilizer(out, *failure);
      return exit_unstable;
    }
    const auto& design = std::get<fc::designed_single>(result);
    const fc::single_stabilizer& s = design.stabilizer;
    print_single_stabilizer(out, design);
    print_report_and_verdict(out, o, design.quality, s.verified.stable);
    if (s.verified.stable) found = found_gains{s.d, std::nullopt, s.pairing};
    return s.verified.stable ? exit_stable : exit_unstable;
  }
  const auto result =
      fc::design_double(t, options, o.has_gamma ? std::optional<double>(o.gamma) : std::nullopt);
  if (const auto* failure = std::get_if<fc::no_stabilizer>(&result)) {
    print_no_stabilizer(out, *failure);
    return exit_unstable;
  }
  const auto& design = std::get<fc::designed_double>(result);
  const fc::double_stabilizer& s = design.stabilizer;
  print_double_stabilizer(out, s);
  print_report_and_verdict(out, o, design.quality, s.verified.stable);
  if (s.verified.stable) found = found_gains{s.d1.d, s.d2, s.d1.pairing};
  return s.verified.stable ? exit_stable : exit_unstable;
}

// The caller's D for --verify, one entry per agent.
fc::cvector parse_verify(const cli_options& o, const fc::transform& t) {
  fc::cvector d = parse_complex_list(o.verify, "verify");
  if (d.size() != t.size()) {
    throw fc::precondition_error("verify", "expected " + std::to_string(t.size()) +
                                               " entries (one per agent), got " +
                                               std::to_string(d.size()));
  }
  return d;
}

// The caller's D with the pairing σ (empty for the identity).
int verify(std::ostream& out, const fc::transform& t, const fc::cvector& d,
           const std::vector<int>& pairing, const cli_options& o,
           std::optional<found_gains>& found) {
  const fc::cmatrix& inverse = t.inverse();
  const fc::quality_options report{o.effort_weight, {}};
  if (!is_double(o)) {
    out << "\nverification of the given D (single integrator)\n";
    print_diagonal(out, "D = diag(d)", d);
    formation::cli::print_pairing(out, pairing, t.size());
    const auto v = fc::verify_single(inverse, d, pairing);
    print_single_verification(out, v);
    print_report_and_verdict(
        out, o,
        o.no_report ? fc::quality_report{} : fc::assess_paired_single(inverse, d, pairing, report),
        v.stable);
    if (v.stable) found = found_gains{d, std::nullopt, pairing};
    return v.stable ? exit_stable : exit_unstable;
  }
  out << "\nverification of the given D₁ (double integrator, D₂ = γD₁)\n";
  print_diagonal(out, "D₁ = diag(d)", d);
  formation::cli::print_pairing(out, pairing, t.size());
  const fc::cvector sigma = fc::paired_eigenvalues(inverse, d, pairing);
  const double bound = fc::gamma_min(sigma);
  if (!o.has_gamma && !std::isfinite(bound)) {
    print_eigenvalues(out, "eigenvalues σ of D₁Φ⁻¹", sigma);
    out << "  gamma_min: inf (some Re σ <= 0: no γ stabilizes this D₁)\n";
    out << "stable: no\n";
    return exit_unstable;
  }
  const double gamma = o.has_gamma ? o.gamma : fc::default_gamma(sigma);
  const fc::cvector d2 = gamma * d;
  const auto v = fc::verify_double(inverse, d, d2, pairing);
  out << "  gamma" << (o.has_gamma ? "" : " (default)") << ": " << format_real(gamma) << '\n';
  out << "  gamma_min: " << format_real(bound) << '\n';
  print_diagonal(out, "D₂ = γD₁", d2);
  print_double_verification(out, v);
  print_report_and_verdict(out, o,
                           o.no_report ? fc::quality_report{}
                                       : fc::assess_paired_double(inverse, d, d2, pairing, report),
                           v.stable);
  if (v.stable) found = found_gains{d, d2, pairing};
  return v.stable ? exit_stable : exit_unstable;
}

int run(const cli_options& o) {
  check_combinations(o);
  // Every input is parsed and checked before anything is printed.
  const fc::transform t = make_transform(o);
  const std::optional<fc::cvector> d =
      o.has_verify ? std::optional<fc::cvector>(parse_verify(o, t)) : std::nullopt;
  const fc::design_options design = d ? fc::design_options{} : make_design_options(o, t);
  const std::vector<int> pairing =
      d ? formation::cli::pairing_for_verification(o.pairing, t.size()) : std::vector<int>{};
  formation::cli::simulate_request simulation = o.simulation;
  if (o.has_avoidance) {
    const std::vector<double> radii = parse_real_list(o.avoidance, "avoidance");
    if (radii.size() != 2) {
      throw fc::precondition_error("avoidance", "expected R,r (two numbers)");
    }
    try {  // checked before anything is printed
      (void)fc::avoidance_radii(radii[0], radii[1]);
    } catch (const fc::precondition_error& e) {  // both radii come from --avoidance R,r
      throw fc::precondition_error("avoidance", e.what());
    }
    simulation.avoidance.emplace(radii[0], radii[1]);
  }
  std::ostream& out = std::cout;
  print_transform(out, t);
  print_analysis(out, fc::analyze(t));
  std::optional<found_gains> found;
  const int code = d ? verify(out, t, *d, pairing, o, found) : stabilize(out, t, o, design, found);
  if (!o.has_simulate || !found) return code;
  return formation::cli::run_simulation(out, t, found->d, found->d2, found->pairing, simulation);
}

int cli_main(int argc, char** argv) {
  CLI::App app{
      "formation-cli: analyse a formation transform Φ and find a diagonal stabilizing "
      "matrix D (every eigenvalue of DΦ⁻¹ with positive real part), or verify a given one.",
      "formation-cli"};
  cli_options options;
  const cli_definition definition = define_options(app, options);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? exit_stable : exit_bad_input;
  }
  record_presence(definition, options);

  try {
    return run(options);
  } catch (const fc::precondition_error& e) {
    std::cout.flush();
    std::cerr << "formation-cli: invalid input: " << e.what() << " (field: " << e.field() << ")\n";
    return exit_bad_input;
  } catch (const std::exception& e) {
    std::cout.flush();
    std::cerr << "formation-cli: internal error: " << e.what() << '\n';
    return exit_internal_error;
  }
}

}  // namespace

// What escapes cli_main (an allocation failing while the options are
// defined, say) ends the program with the internal-error code instead of
// std::terminate.
int main(int argc, char** argv) {
  try {
    return cli_main(argc, argv);
  } catch (...) {
    std::fputs("formation-cli: internal error\n", stderr);
    return exit_internal_error;
  }
}
