# formation::core — the pure mathematics: Eigen, header-only Boost.Odeint and the
# standard library; no sockets, no JSON, no clocks.
add_library(formation_core
  src/error.cpp
  src/linalg.cpp
  src/spectrum.cpp
  src/transform.cpp
  src/transform_analysis.cpp
  src/lyapunov.cpp
  src/time_function.cpp
  src/formation.cpp
  src/neighbour_grid.cpp
  src/potential.cpp
  src/dynamics.cpp
  src/simulation.cpp
  src/simulation_parts.cpp
  src/simulation_report.cpp
  src/pairing.cpp
  src/verification.cpp
  src/eigen_kernels_real.cpp
  src/eigen_back_substitution.cpp
  src/eigen_kernels_complex.cpp
  src/arrowhead.cpp
  src/greedy_builder_real.cpp
  src/greedy_builder_complex.cpp
  src/component_search.cpp
  src/unit_step_candidate.cpp
  src/level_candidate.cpp
  src/chain_start.cpp
  src/stabilizer.cpp
  src/pairing_search.cpp
  src/margin_polish.cpp
  src/double_integrator.cpp
  src/quality.cpp
  src/quality_lyapunov.cpp
  src/quality_transient.cpp
  src/objective_values.cpp
  src/objective_descent.cpp
  src/objective_peak.cpp
  src/objectives.cpp
  src/stabilizer_design.cpp
  src/eigenvalue_assignment.cpp)
add_library(formation::core ALIAS formation_core)
target_include_directories(formation_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# Boost: only the header-only Odeint, inside simulation.cpp (nothing is linked).
find_package(Boost 1.74 REQUIRED)
target_link_libraries(formation_core
  PUBLIC Eigen3::Eigen
  PRIVATE formation::project_options Boost::headers)
