# Google Benchmark programs (Debian's libbenchmark-dev). Meant for Release
# builds; scripts/test.sh runs each one briefly as a smoke test.
find_package(benchmark REQUIRED)

add_executable(stabilizer_bench stabilizer_bench.cpp)
target_link_libraries(stabilizer_bench
  PRIVATE formation::core formation::project_options
          benchmark::benchmark benchmark::benchmark_main)

add_executable(simulation_bench simulation_bench.cpp)
target_link_libraries(simulation_bench
  PRIVATE formation::core formation::project_options
          benchmark::benchmark benchmark::benchmark_main)

add_executable(frame_bench frame_bench.cpp)
target_link_libraries(frame_bench
  PRIVATE formation::api formation::project_options
          benchmark::benchmark benchmark::benchmark_main)

# stream_load: a plain load generator (CLI11, not Google Benchmark) for the
# WebSocket stream; bench/stream_bench.sh runs it against a server. Built into
# tools/, not bench/: the smoke run of scripts/test.sh runs every executable
# of bench/ with --benchmark_min_time, which it does not take.
find_package(Boost 1.74 REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(Threads REQUIRED)

add_executable(stream_load stream_load.cpp)
target_link_libraries(stream_load
  PRIVATE formation::project_options Boost::headers CLI11::CLI11 nlohmann_json::nlohmann_json
          Threads::Threads)
set_target_properties(stream_load PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tools)

# stabilizer_report: the table of docs/stabilizers.md (a plain program, into tools/).
add_executable(stabilizer_report stabilizer_report.cpp)
target_link_libraries(stabilizer_report PRIVATE formation::core formation::project_options)
set_target_properties(stabilizer_report PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tools)

# default_study: the simulations behind the default pairing and objective
# (docs/stabilizers.md, "Defaults"; a plain program, into tools/).
add_executable(default_study default_study.cpp)
target_link_libraries(default_study PRIVATE formation::core formation::project_options)
set_target_properties(default_study PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tools)
