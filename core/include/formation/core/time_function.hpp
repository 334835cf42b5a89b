#pragma once
// Scalar functions of time with exact first and second derivatives, for the
// scale s(t), rotation θ(t) and centroid c(t) of a desired formation (docs/mathematics.md §5).
#include <variant>
#include <vector>

namespace formation::core {

// f(t), f'(t), f''(t) at one t.
struct time_jet {
  double value = 0.0;
  double first = 0.0;
  double second = 0.0;
};

// A constant, a ramp offset + rate·t, a sinusoid offset + amplitude·sin(ωt + φ),
// or a sum of such functions. Parameters are checked to be finite.
class time_function {
 public:
  struct constant_term {
    double value = 0.0;
  };
  struct linear_term {
    double offset = 0.0;
    double rate = 0.0;
  };
  struct sine_term {
    double offset = 0.0;
    double amplitude = 0.0;
    double omega = 0.0;
    double phase = 0.0;
  };
  struct sum_term {
    std::vector<time_function> terms;
  };
  using term = std::variant<constant_term, linear_term, sine_term, sum_term>;

  time_function() = default;  // the constant 0
  static time_function constant(double value);
  static time_function linear(double offset, double rate);
  static time_function sine(double offset, double amplitude, double omega, double phase);
  static time_function sum(std::vector<time_function> terms);

  [[nodiscard]] time_jet evaluate(double t) const;
  [[nodiscard]] double value(double t) const { return evaluate(t).value; }
  [[nodiscard]] const term& definition() const noexcept { return term_; }

 private:
  explicit time_function(term t) : term_(std::move(t)) {}
  term term_ = constant_term{};
};

}  // namespace formation::core
