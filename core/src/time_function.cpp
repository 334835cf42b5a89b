#include "formation/core/time_function.hpp"

#include <cmath>
#include <string>

#include "formation/core/error.hpp"

namespace formation::core {
namespace {

double finite(double v, const char* field) {
  if (!std::isfinite(v)) {
    throw precondition_error(field, std::string(field) + " must be a finite number");
  }
  return v;
}

template <class... Visitors>
struct overloaded : Visitors... {
  using Visitors::operator()...;
};
template <class... Visitors>
overloaded(Visitors...) -> overloaded<Visitors...>;

}  // namespace

time_function time_function::constant(double value) {
  return time_function(constant_term{finite(value, "value")});
}

time_function time_function::linear(double offset, double rate) {
  return time_function(linear_term{finite(offset, "offset"), finite(rate, "rate")});
}

time_function time_function::sine(double offset, double amplitude, double omega, double phase) {
  return time_function(sine_term{finite(offset, "offset"), finite(amplitude, "amplitude"),
                                 finite(omega, "omega"), finite(phase, "phase")});
}

time_function time_function::sum(std::vector<time_function> terms) {
  return time_function(sum_term{std::move(terms)});
}

time_jet time_function::evaluate(double t) const {
  return std::visit(overloaded{
                        [](const constant_term& c) {
                          return time_jet{c.value, 0.0, 0.0};
                        },
                        [t](const linear_term& l) {
                          return time_jet{l.offset + l.rate * t, l.rate, 0.0};
                        },
                        [t](const sine_term& s) {
                          const double angle = s.omega * t + s.phase;
                          const double sin_a = std::sin(angle);
                          return time_jet{s.offset + s.amplitude * sin_a,
                                          s.amplitude * s.omega * std::cos(angle),
                                          -s.amplitude * s.omega * s.omega * sin_a};
                        },
                        [t](const sum_term& s) {
                          time_jet total;
                          for (const time_function& f : s.terms) {
                            const time_jet j = f.evaluate(t);
                            total.value += j.value;
                            total.first += j.first;
                            total.second += j.second;
                          }
                          return total;
                        },
                    },
                    term_);
}

}  // namespace formation::core
