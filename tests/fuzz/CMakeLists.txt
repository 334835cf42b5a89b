# The fuzz targets (docs/testing.md). Each target's source is compiled once
# and linked twice: into a replay driver, always, which ctest runs over the
# target's corpus and regression inputs (in every tree), and with
# FORMATION_FUZZ (clang) into a libFuzzer binary that scripts/test.sh runs.
find_package(Boost 1.74 REQUIRED)

add_library(formation_fuzz_check STATIC fuzz_check.cpp)
target_link_libraries(formation_fuzz_check
  PUBLIC formation::api PRIVATE formation::project_options)

add_library(formation_fuzz_replay_main OBJECT replay_main.cpp)
target_link_libraries(formation_fuzz_replay_main PRIVATE formation::project_options)

function(formation_fuzz_target name)
  add_library(${name}_input OBJECT ${name}.cpp)
  target_link_libraries(${name}_input
    PUBLIC formation_fuzz_check formation::api
    PRIVATE formation::project_options formation_fuzz_coverage ${ARGN})

  add_executable(${name}_replay)
  target_link_libraries(${name}_replay
    PRIVATE ${name}_input formation_fuzz_replay_main formation::project_options)
  add_test(NAME fuzz.${name}.replay
    COMMAND ${name}_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}
            ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
  set_tests_properties(fuzz.${name}.replay PROPERTIES LABELS fuzz TIMEOUT 300)

  if(FORMATION_FUZZ)
    add_executable(${name})
    target_link_libraries(${name} PRIVATE ${name}_input formation::project_options)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  endif()
endfunction()

formation_fuzz_target(fuzz_http formation::server)
formation_fuzz_target(fuzz_json)
