# formation-server: the Boost.Beast transport in front of formation::api.
find_package(Boost 1.74 REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(spdlog REQUIRED)
find_package(Threads REQUIRED)

# The transport as a library (the tests and the fuzzers link it) and the
# program around it. The session and the listener are separate translation
# units: Beast's headers dominate the build, and two files compile in parallel.
add_library(formation_server
  src/request_gate.cpp
  src/http_server.cpp
  src/http_session.cpp
  src/pieces_writer.cpp
  src/stream_connection.cpp
  src/json_stream.cpp
  src/foxglove_stream.cpp)
add_library(formation::server ALIAS formation_server)
target_include_directories(formation_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
# Beast's string_view is std::string_view, as everywhere else in the code.
target_compile_definitions(formation_server PUBLIC BOOST_BEAST_USE_STD_STRING_VIEW)
target_link_libraries(formation_server
  PUBLIC formation::api Boost::headers Threads::Threads
  PRIVATE formation::project_options formation_fuzz_coverage)
target_precompile_headers(formation_server PRIVATE <boost/beast/core.hpp> <boost/beast/http.hpp>
                          <boost/beast/websocket.hpp>
                          <nlohmann/json.hpp>)

add_executable(formation-server src/main.cpp)
target_link_libraries(formation-server
  PRIVATE formation::server formation::project_options CLI11::CLI11 spdlog::spdlog)
# The viewer's files are served from the source tree unless --web-root says
# otherwise (the README's run command runs the build in place).
target_compile_definitions(formation-server
  PRIVATE FORMATION_DEFAULT_WEB_ROOT="${PROJECT_SOURCE_DIR}/clients/web")

