# formation-cli: a command-line client of formation::core.
find_package(CLI11 CONFIG REQUIRED)

add_executable(formation-cli formation_cli.cpp simulate_command.cpp design_report.cpp)
target_link_libraries(formation-cli
  PRIVATE formation::core formation::project_options CLI11::CLI11)

if(FORMATION_BUILD_TESTS)
  # Every test runs formation-cli through check_cli.sh:
  #   sh check_cli.sh EXPECTED_EXIT_CODE [REGEX...] -- formation-cli [ARGS...]
  # which checks the exit code AND that the output matches every regex
  # (PASS_REGULAR_EXPRESSION alone would ignore the exit code). add_test is
  # called directly, not through a function, so that a quoted argument such as
  # "0,1;1,0" reaches the program as one argument.
  set(check sh ${CMAKE_CURRENT_SOURCE_DIR}/tests/check_cli.sh)
  set(cli $<TARGET_FILE:formation-cli>)

  add_test(NAME cli.default
    COMMAND ${check} 0 "kind: jacobi" "leading principal minors" "Lyapunov certificate .*: yes" "stable: yes" -- ${cli})
  add_test(NAME cli.paper
    COMMAND ${check} 0 "kind: paper_hexagon" "leading minors vanish: yes" "stable: yes"
            -- ${cli} --paper)
  # Φ = [[0,1],[1,0]] is its own inverse: zero diagonal, so trace(DΦ⁻¹) = 0.
  add_test(NAME cli.zero_diagonal_impossible
    COMMAND ${check} 1 "proved_impossible" "trace" "stable: no" -- ${cli} --matrix "0,1;1,0")
  add_test(NAME cli.jacobi_too_small
    COMMAND ${check} 2 "invalid input" -- ${cli} --jacobi 1)
  add_test(NAME cli.bad_matrix_entry
    COMMAND ${check} 2 "field: matrix/0/1" -- ${cli} --matrix "1,x;0,1")
  add_test(NAME cli.ragged_matrix
    COMMAND ${check} 2 "field: matrix/1" -- ${cli} --matrix "1,2;3")
  add_test(NAME cli.unknown_option
    COMMAND ${check} 2 -- ${cli} --no-such-option)
  add_test(NAME cli.double_integrator
    COMMAND ${check} 0 "gamma_min: " "decay rate" "Lyapunov certificate .*: yes" "stable: yes" -- ${cli} --dynamics double)
  # At a fixed rate a γ below γ_min is refused; without one D₁ is scaled up.
  add_test(NAME cli.gamma_too_small
    COMMAND ${check} 1 "gamma_too_small" -- ${cli} --dynamics double --gamma 0.01 --rate 1)
  add_test(NAME cli.gamma_below_the_bound_scales_d1
    COMMAND ${check} 0 "gamma: 0.01" "stable: yes" -- ${cli} --dynamics double --gamma 0.01)
  add_test(NAME cli.masses
    COMMAND ${check} 0 "n: 4" "masses 1 2 3 4" "stable: yes" -- ${cli} --masses 1,2,3,4)
  add_test(NAME cli.rate
    COMMAND ${check} 0 "min Re λ: 2$" "stable: yes" -- ${cli} --jacobi 5 --rate 2)
  # The paper's printed D for its own 6-agent transform (eq (phi)) is unstable.
  add_test(NAME cli.paper_printed_d_unstable
    COMMAND ${check} 1 "verification of the given D" "stable: no"
            -- ${cli} --paper
               --verify=-1.4140-1.4140i,-2.4498+2.4498i,-4.6189-2.3095i,-3.7244+1.8622i,-1.6117i,0.0340)
  add_test(NAME cli.verify_wrong_size
    COMMAND ${check} 2 "field: verify" -- ${cli} --jacobi 3 --verify 1,2)

  # --simulate: the paper's scenario (eq (phi), hexagon of side 2, c(t) = t + i sin t,
  # R = 1, r = 0.4, min Re λ = 1, 20 s) with the unpolished D tracks to < 1e-5.
  add_test(NAME cli.simulate_paper_scenario
    COMMAND ${check} 0 "final error ‖z − z_d‖: [0-9.]+e-0[6-9]" "collisions: 0" "stopped: completed"
            "agents off their goal: 0" "wall time: [0-9.]+ ms"
            -- ${cli} --paper --rate 1 --no-polish --simulate 20 --formation paper --avoidance 1,0.4
               --start line)
  add_test(NAME cli.simulate_in_xi
    COMMAND ${check} 0 "domain xi" "final error ‖z − z_d‖: [0-9.]+e-0[6-9]" "collisions: 0"
            -- ${cli} --paper --rate 1 --no-polish --simulate 20 --formation paper --avoidance 1,0.4
               --start line --domain xi)
  # The swap through the centre on the last-agent-first chain: everybody arrives.
  add_test(NAME cli.simulate_swap_last_agent_first
    COMMAND ${check} 0 "agents off their goal: 0" "collisions: 0" "avoidance events: [1-9]"
            -- ${cli} --jacobi 16 --last-agent-first --rate 1 --simulate 60 --side 2
               --avoidance 1,0.4 --start antipodes --tolerance 1e-7)
  add_test(NAME cli.simulate_double_integrator
    COMMAND ${check} 0 "double integrator" "stopped: completed"
            -- ${cli} --dynamics double --simulate 60 --start line)
  add_test(NAME cli.simulate_bad_radii
    COMMAND ${check} 2 "field: avoidance[)]" -- ${cli} --simulate 5 --avoidance 0.4,1)
  add_test(NAME cli.simulate_bad_duration
    COMMAND ${check} 2 "field: simulate" -- ${cli} --simulate -1)
  add_test(NAME cli.simulate_paper_formation_needs_six
    COMMAND ${check} 2 "field: formation" -- ${cli} --jacobi 5 --simulate 5 --formation paper)

  # The quality report of K = diag(1, 3) (Φ = I, the caller's D): every
  # figure in closed form. J = Σ (1 + r k²)/(2k) with r = 4: 5/2 + 37/6;
  # optimum n√r = 4; delay margin (π/2)/3; sampling limit 2/3; stability
  # radius min k = 1, relative to ‖K‖₂ = 3; ‖e^{−Kt}‖ = e^{−t}.
  add_test(NAME cli.report_of_a_diagonal_gain
    COMMAND ${check} 0 "decay rate: 1 [(]certified: 0.99" "transient peak .*: \\[1, 1\\] at t = 0 "
            "LQ cost J: 8.66667 [(]unstructured optimum 4, ratio 2.16667[)]"
            "stability radius: 1 [(]relative 0.333333[)]" "delay margin: 0.523599"
            "sampling limit: 0.666667" "gain norm ‖K‖₂: 3, gain spread max.d./min.d.: 3"
            "stable: yes"
            -- ${cli} --matrix "1,0;0,1" --verify 1,3 --effort-weight 4)
  add_test(NAME cli.no_report
    COMMAND sh -c "out=$(\"$0\" --jacobi 4 --no-report) && ! printf '%s' \"$out\" | grep -q 'quality report'"
            ${cli})
  # Jacobi n = 6's D found with the matched pairing σ = 1 2 3 4 5 0 (printed
  # to six digits): stable with that pairing, unstable with the given one.
  add_test(NAME cli.verify_with_a_pairing
    COMMAND ${check} 0 "pairing σ .*: 1 2 3 4 5 0$" "stable: yes"
            -- ${cli} --jacobi 6 --pairing 1,2,3,4,5,0
               --verify 0.687888,2.77894,0.928661,1.06004,1.15308,1.43099)
  add_test(NAME cli.verify_without_its_pairing
    COMMAND ${check} 1 "pairing σ .*: 0 1 2 3 4 5  [(]given[)]" "stable: no"
            -- ${cli} --jacobi 6 --verify 0.687888,2.77894,0.928661,1.06004,1.15308,1.43099)
  # The lq objective with the matched pairing: J_opt = n√r = 6 at r = 1.
  add_test(NAME cli.lq_with_the_matched_pairing
    COMMAND ${check} 0 "objective: lq" "descent: .* after [0-9]+ steps"
            "unstructured optimum 6, ratio" "min Re λ: 1$" "stable: yes"
            -- ${cli} --jacobi 6 --pairing matched --objective lq --rate 1)
  add_test(NAME cli.assign
    COMMAND ${check} 0 "objective: assign" "assignment: residual" "^    1[+]0i$" "^    2[+]0i$"
            "^    3[+]0i$" "^    4[+]0i$" "stable: yes"
            -- ${cli} --jacobi 4 --objective assign --spectrum 1,2,3,4)
  add_test(NAME cli.assign_needs_a_spectrum
    COMMAND ${check} 2 "field: objective" -- ${cli} --jacobi 4 --objective assign)
  add_test(NAME cli.pairing_not_a_permutation
    COMMAND ${check} 2 "field: pairing[)]" -- ${cli} --jacobi 4 --pairing 0,1,1,2)
  add_test(NAME cli.pairing_entry_not_an_index
    COMMAND ${check} 2 "field: pairing/2" -- ${cli} --jacobi 4 --pairing 0,1,x,2)
  add_test(NAME cli.matched_pairing_not_with_verify
    COMMAND ${check} 2 "field: pairing[)]" -- ${cli} --jacobi 3 --pairing matched --verify 1,2,3)
  add_test(NAME cli.double_integrator_objective
    COMMAND ${check} 2 "field: objective" -- ${cli} --dynamics double --objective lq)
  # The simulation drives coordinate k by agent σ[k]'s error, as the D was found.
  add_test(NAME cli.simulate_with_the_matched_pairing
    COMMAND ${check} 0 "pairing σ .*: 1 2 3 4 5 0$" "final error ‖z − z_d‖: [0-9.]+e-0[6-9]"
            "agents off their goal: 0" "stopped: completed"
            -- ${cli} --jacobi 6 --pairing matched --rate 1 --simulate 20 --start line)

  get_property(cli_tests DIRECTORY PROPERTY TESTS)
  set_tests_properties(${cli_tests} PROPERTIES LABELS cli TIMEOUT 60)
endif()
