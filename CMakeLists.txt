cmake_minimum_required(VERSION 3.20)
project(formation_server VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(FORMATION_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" OFF)
option(FORMATION_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(FORMATION_BUILD_TESTS "Build the test suite" ON)
option(FORMATION_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)

include(cmake/project_options.cmake)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

if(FORMATION_BUILD_TESTS)
  enable_testing()
endif()

add_subdirectory(core)
add_subdirectory(api)
add_subdirectory(server)
add_subdirectory(clients/cli)
if(FORMATION_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(FORMATION_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
