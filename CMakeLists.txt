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
option(FORMATION_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; implies instrumentation)" OFF)
option(FORMATION_TSAN "Build with ThreadSanitizer (not with FORMATION_SANITIZE)" OFF)
# A formation_core built in another tree, linked instead of building core/
# here: the ThreadSanitizer tree takes the release tree's (docs/testing.md).
set(FORMATION_CORE_LIBRARY "" CACHE FILEPATH
    "Link this libformation_core.a instead of building core/ (its headers stay core/include)")

include(cmake/project_options.cmake)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

if(FORMATION_BUILD_TESTS)
  enable_testing()
endif()

if(FORMATION_CORE_LIBRARY)
  add_library(formation_core STATIC IMPORTED)
  set_target_properties(formation_core PROPERTIES
    IMPORTED_LOCATION ${FORMATION_CORE_LIBRARY}
    INTERFACE_INCLUDE_DIRECTORIES ${PROJECT_SOURCE_DIR}/core/include
    INTERFACE_LINK_LIBRARIES Eigen3::Eigen)
  add_library(formation::core ALIAS formation_core)
else()
  add_subdirectory(core)
endif()
add_subdirectory(api)
add_subdirectory(server)
add_subdirectory(clients/cli)
if(FORMATION_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(FORMATION_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
