# Warnings and sanitizers for every target of the project, through one interface
# target, so that third-party code found by find_package is not affected.
add_library(formation_project_options INTERFACE)
add_library(formation::project_options ALIAS formation_project_options)

target_compile_options(formation_project_options INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wsign-conversion
  -Wnon-virtual-dtor -Wold-style-cast -Woverloaded-virtual
  -Wdouble-promotion -Wimplicit-fallthrough)
if(FORMATION_WARNINGS_AS_ERRORS)
  target_compile_options(formation_project_options INTERFACE -Werror)
endif()

if(FORMATION_SANITIZE)
  target_compile_options(formation_project_options INTERFACE
    -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  target_link_options(formation_project_options INTERFACE -fsanitize=address,undefined)
endif()

# ThreadSanitizer: for the tree that runs the concurrent code (the API's job
# pool, streams and store, the transport) under it; see docs/testing.md.
if(FORMATION_TSAN)
  if(FORMATION_SANITIZE)
    message(FATAL_ERROR "FORMATION_TSAN and FORMATION_SANITIZE cannot be combined")
  endif()
  target_compile_options(formation_project_options INTERFACE
    -fsanitize=thread -fno-omit-frame-pointer)
  target_link_options(formation_project_options INTERFACE -fsanitize=thread)
endif()

# libFuzzer (clang only): the libraries the fuzzers under tests/fuzz/ call
# get coverage instrumentation through formation_fuzz_coverage (linked by
# api/, server/ and the fuzz targets themselves), so that the fuzzers are
# guided by them; core/ is left out: its numerical loops would run several
# times slower in every test of the sanitizer tree. The instrumentation's
# callbacks are satisfied by the sanitizer runtime in the other executables.
add_library(formation_fuzz_coverage INTERFACE)
if(FORMATION_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "FORMATION_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++-14")
  endif()
  target_compile_options(formation_fuzz_coverage INTERFACE -fsanitize=fuzzer-no-link)
endif()
