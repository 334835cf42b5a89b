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
