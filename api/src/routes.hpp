#pragma once
// Internal: the route table, built by build_route_table from the routes
// each resource file registers.
#include <functional>
#include <string>
#include <vector>

#include "formation/api/admission.hpp"
#include "formation/api/limits.hpp"
#include "formation/api/metrics.hpp"
#include "formation/api/router.hpp"
#include "formation/api/simulation_jobs.hpp"
#include "formation/api/store.hpp"
#include "formation/api/sweep_workers.hpp"

namespace formation::api::detail {

// What the routes answer from.
struct route_context {
  store& db;
  const limits& bounds;
  metrics& stats;
  admission& slots;
  simulation_jobs& jobs;
  sweep_workers* sweeps;  // null: this server computes no sweep runs
  // Why the transport is not ready (empty: it is); the function may be set
  // after the table is built.
  const std::function<std::vector<std::string>()>* readiness;
};

// Every REST route and every WebSocket upgrade the API serves.
void build_route_table(router& r, const route_context& c);

void add_transform_routes(router& r, store& db, const limits& bounds);
void add_stabilizer_routes(router& r, store& db, const limits& bounds);
// Brings stabilizers stored in an earlier format to today's (names, pairing,
// quality report); returns the ids of documents that cannot be read.
std::vector<std::string> upgrade_stored_stabilizers(store& db, const limits& bounds);
void add_formation_routes(router& r, store& db, const limits& bounds);
void add_simulation_routes(router& r, store& db, const limits& bounds, admission& slots,
                           simulation_jobs& jobs);
void add_potential_routes(router& r, store& db, const limits& bounds);
void add_stream_routes(router& r, const limits& bounds);
void add_sweep_routes(router& r, const route_context& c);

}  // namespace formation::api::detail
