// libFuzzer target: JSON text -> the conversions to the core's types that
// every POST body and stream message goes through. The first byte picks the
// conversion, the rest is the text. A conversion either succeeds (and its
// document can be written out, as the store and the response would) or
// throws what the router answers with a 4xx problem (fuzz_check.hpp).
#include <cstddef>
#include <cstdint>
#include <string>
#include <variant>

#include "formation/api/formation_json.hpp"
#include "formation/api/json_codec.hpp"
#include "formation/api/limits.hpp"
#include "formation/api/simulation_json.hpp"
#include "formation/api/sqlite_store.hpp"
#include "formation/api/store.hpp"
#include "formation/api/stream_protocol.hpp"
#include "formation/api/transform_json.hpp"
#include "fuzz_check.hpp"

namespace {

using namespace formation;
using api::json;

// Small, so that a conversion that computes (a stabilizer, an inverse)
// stays fast; every check of a limit is still reached.
api::limits fuzz_limits() {
  api::limits l;
  l.max_agents = 8;
  l.max_steps = 20'000;
  l.max_samples = 200;
  return l;
}

// Transforms and formations by id resolve against an empty store (404s).
api::store& empty_store() {
  static api::sqlite_store db(":memory:");
  return db;
}

// Every text is parsed as the server parses it, with the depth limit.
json parsed(const std::string& text) {
  return api::parse_object(text, fuzz_limits().max_json_depth);
}

void time_function(const std::string& text) {
  const json spec = parsed(text);
  const core::time_function f = api::time_function_from_json(spec, "");
  for (const double t : {0.0, 1.0, 1e6}) (void)f.evaluate(t);
}

void stream_message(const std::string& text, const api::limits& bounds) {
  const api::stream::command c = api::stream::parse(text, bounds.max_json_depth);
  if (const auto* s = std::get_if<api::stream::start>(&c)) {
    (void)api::simulation_from_request(s->simulation, empty_store(), bounds).description.dump();
  } else if (const auto* r = std::get_if<api::stream::retarget>(&c)) {
    (void)api::formation_from_spec(r->formation, bounds, "/formation");
  }
}

void convert(std::uint8_t which, const std::string& text) {
  const api::limits bounds = fuzz_limits();
  switch (which % 6) {
    case 0:
      (void)parsed(text).dump();
      break;
    case 1: {  // POST /api/v1/transforms
      const json spec = parsed(text);
      (void)api::transform_document(spec, api::transform_from_spec(spec, bounds)).dump();
      break;
    }
    case 2: {  // POST /api/v1/formations
      const json spec = parsed(text);
      (void)api::formation_document(spec, api::formation_from_spec(spec, bounds)).dump();
      break;
    }
    case 3:
      time_function(text);
      break;
    case 4:  // POST /api/v1/simulations, up to the run itself
      (void)api::simulation_from_request(parsed(text), empty_store(), bounds).description.dump();
      break;
    default:  // a message on /api/v1/stream
      stream_message(text, bounds);
      break;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  try {
    convert(data[0], text);
  } catch (...) {
    fuzz::check_current_problem();
  }
  return 0;
}
