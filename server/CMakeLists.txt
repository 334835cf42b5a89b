# formation-server: the Boost.Beast transport in front of formation::api.
find_package(Boost 1.74 REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(spdlog REQUIRED)
find_package(Threads REQUIRED)

# The session and the listener are separate translation units: Beast's
# headers dominate the build, and two files compile in parallel.
add_executable(formation-server
  src/main.cpp
  src/http_server.cpp
  src/http_session.cpp
  src/stream_connection.cpp
  src/json_stream.cpp
  src/foxglove_stream.cpp)
target_link_libraries(formation-server
  PRIVATE formation::api formation::project_options Boost::headers CLI11::CLI11 spdlog::spdlog
          Threads::Threads)
# The viewer's files are served from the source tree unless --web-root says
# otherwise (the README's run command runs the build in place).
target_compile_definitions(formation-server
  PRIVATE FORMATION_DEFAULT_WEB_ROOT="${PROJECT_SOURCE_DIR}/clients/web")
target_precompile_headers(formation-server PRIVATE <boost/beast/core.hpp> <boost/beast/http.hpp>
                          <boost/beast/websocket.hpp>
                          <nlohmann/json.hpp>)
