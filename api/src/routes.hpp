#pragma once
// Internal: each resource file registers its routes.
#include <string>
#include <vector>

#include "formation/api/limits.hpp"
#include "formation/api/metrics.hpp"
#include "formation/api/simulation_jobs.hpp"
#include "formation/api/router.hpp"
#include "formation/api/store.hpp"

namespace formation::api::detail {

void add_transform_routes(router& r, store& db, const limits& bounds);
void add_stabilizer_routes(router& r, store& db, const limits& bounds);
// Brings stabilizers stored in an earlier format to today's (names, pairing,
// quality report); returns the ids of documents that cannot be read.
std::vector<std::string> upgrade_stored_stabilizers(store& db, const limits& bounds);
void add_formation_routes(router& r, store& db, const limits& bounds);
void add_simulation_routes(router& r, store& db, const limits& bounds, metrics& stats,
                           simulation_jobs& jobs);
void add_potential_routes(router& r, store& db, const limits& bounds);

}  // namespace formation::api::detail
