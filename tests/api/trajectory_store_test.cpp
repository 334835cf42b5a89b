// Trajectories in the store, a chunk at a time: what is read back (as
// samples, as the JSON body, as CSV) is what was written, whatever the chunk
// boundaries; a full store leaves nothing behind; a schema-2 database's
// trajectories are still readable after the upgrade.
#include "formation/api/trajectory_store.hpp"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <filesystem>
#include <limits>
#include <sstream>

#include "formation/api/http_types.hpp"
#include "formation/api/json_codec.hpp"
#include "formation/api/sqlite_store.hpp"

namespace {

using namespace formation;
using nlohmann::json;

// k = 0, 1, …: n agents, a velocity when asked, an infinite distance first.
std::vector<core::simulation_sample> samples(int count, int n, bool velocity) {
  std::vector<core::simulation_sample> out;
  for (int k = 0; k < count; ++k) {
    core::simulation_sample s;
    s.t = 0.25 * k;
    s.z = core::cvector::Constant(n, core::complex{1.0 * k, -1.0});
    s.z[0] = core::complex{0.5, 1.0 / (k + 1)};
    s.xi = core::cvector::Constant(n, core::complex{0.25, 2.0 * k});
    if (velocity) s.velocity = core::cvector::Constant(n, core::complex{-3.0, 1e-300});
    s.error = 1.0 / (k + 3);
    s.min_distance = k == 0 ? std::numeric_limits<double>::infinity() : 1.5 + k;
    out.push_back(s);
  }
  return out;
}

// The body as the DOM serializer writes it, built without the chunk code.
json expected_body(const std::vector<core::simulation_sample>& in) {
  json out = {{"t", json::array()},
              {"z", json::array()},
              {"xi", json::array()},
              {"error", json::array()},
              {"min_distance", json::array()}};
  const bool velocity = !in.empty() && in.front().velocity.size() > 0;
  if (velocity) out["velocity"] = json::array();
  for (const auto& s : in) {
    out["t"].push_back(s.t);
    out["z"].push_back(s.z);
    out["xi"].push_back(s.xi);
    if (velocity) out["velocity"].push_back(s.velocity);
    out["error"].push_back(s.error);
    out["min_distance"].push_back(std::isfinite(s.min_distance) ? json(s.min_distance) : json());
  }
  return out;
}

std::string body_of(api::body_pieces pieces) {
  api::response r;
  r.body_pieces = std::move(pieces);
  return api::whole_body(r);
}

TEST(TrajectoryStore, ChunksHoldAboutTheSameNumberOfSampleAgents) {
  EXPECT_EQ(api::samples_per_chunk(1), api::chunk_sample_agents);
  EXPECT_EQ(api::samples_per_chunk(1000), api::chunk_sample_agents / 1000);
  EXPECT_EQ(api::samples_per_chunk(1'000'000), 1);
  EXPECT_EQ(api::samples_per_chunk(0), api::chunk_sample_agents);
}

TEST(TrajectoryStore, TheJsonBodyIsTheWholeTrajectoryOverManyChunks) {
  api::sqlite_store db(":memory:");
  const int n = 5000;  // 3 samples a chunk: 10 samples are 4 chunks
  ASSERT_EQ(api::samples_per_chunk(n), 3);
  const auto in = samples(10, n, true);
  api::store_trajectory(db, "si_1", in);
  EXPECT_TRUE(db.trajectory_chunk_at("si_1", 3).has_value());
  EXPECT_FALSE(db.trajectory_chunk_at("si_1", 4).has_value());
  const std::string body = body_of(api::trajectory_json_pieces(db, "si_1"));
  EXPECT_EQ(json::parse(body), expected_body(in));
}

TEST(TrajectoryStore, SamplesReadBackChunkByChunk) {
  api::sqlite_store db(":memory:");
  const auto in = samples(7, 4000, false);  // 4 a chunk
  api::store_trajectory(db, "si_2", in);
  std::vector<core::simulation_sample> out;
  int chunks = 0;
  EXPECT_TRUE(api::for_each_chunk(db, "si_2", [&](const auto& part) {
    ++chunks;
    out.insert(out.end(), part.begin(), part.end());
    return true;
  }));
  EXPECT_EQ(chunks, 2);
  ASSERT_EQ(out.size(), in.size());
  for (std::size_t k = 0; k < in.size(); ++k) {
    EXPECT_EQ(out[k].t, in[k].t);
    EXPECT_TRUE(out[k].z.isApprox(in[k].z, 0.0)) << "sample " << k;
    EXPECT_TRUE(out[k].xi.isApprox(in[k].xi, 0.0)) << "sample " << k;
    EXPECT_EQ(out[k].velocity.size(), 0);
    EXPECT_EQ(out[k].error, in[k].error);
    EXPECT_EQ(out[k].min_distance, in[k].min_distance);  // ∞ read back as ∞
  }
  EXPECT_FALSE(api::for_each_chunk(db, "si_none", [](const auto&) { return true; }));
}

TEST(TrajectoryStore, NonFiniteStatesReadBackAsNan) {
  api::sqlite_store db(":memory:");
  auto in = samples(2, 2, true);
  in[1].z[1] = core::complex{std::numeric_limits<double>::infinity(), 0.0};
  api::store_trajectory(db, "si_3", in);
  std::vector<core::simulation_sample> out;
  api::for_each_chunk(db, "si_3", [&](const auto& part) {
    out = part;
    return true;
  });
  ASSERT_EQ(out.size(), 2u);
  EXPECT_TRUE(std::isnan(out[1].z[1].real()));
  EXPECT_EQ(out[1].z[0], in[1].z[0]);
}

TEST(TrajectoryStore, CsvHasOneLinePerSampleAndAgent) {
  api::sqlite_store db(":memory:");
  const auto in = samples(5, 3, true);
  api::store_trajectory(db, "si_4", in);
  std::istringstream lines(body_of(api::trajectory_csv_pieces(db, "si_4")));
  std::string line;
  std::getline(lines, line);
  EXPECT_EQ(line, "t,agent,x,y,xi_re,xi_im,vx,vy");
  int count = 0;
  while (std::getline(lines, line)) {
    const auto k = static_cast<std::size_t>(count / 3);
    const int agent = count % 3;
    std::istringstream fields(line);
    std::vector<double> values;
    for (std::string field; std::getline(fields, field, ',');) values.push_back(std::stod(field));
    ASSERT_EQ(values.size(), 8u) << line;
    EXPECT_EQ(values[0], in[k].t);
    EXPECT_EQ(values[1], static_cast<double>(agent));
    EXPECT_EQ(values[2], in[k].z[agent].real());
    EXPECT_EQ(values[3], in[k].z[agent].imag());
    EXPECT_EQ(values[5], in[k].xi[agent].imag());
    EXPECT_EQ(values[7], in[k].velocity[agent].imag());  // 1e-300 exactly
    ++count;
  }
  EXPECT_EQ(count, 5 * 3);
}

TEST(TrajectoryStore, ARunWithoutSamplesHasAnEmptyTrajectory) {
  api::sqlite_store db(":memory:");
  api::store_trajectory(db, "si_5", {});
  EXPECT_EQ(json::parse(body_of(api::trajectory_json_pieces(db, "si_5"))),
            json({{"t", json::array()},
                  {"z", json::array()},
                  {"xi", json::array()},
                  {"error", json::array()},
                  {"min_distance", json::array()}}));
}

TEST(TrajectoryStore, WritingAgainReplacesTheTrajectory) {
  api::sqlite_store db(":memory:");
  api::store_trajectory(db, "si_6", samples(10, 5000, false));
  const auto shorter = samples(2, 5000, false);
  api::store_trajectory(db, "si_6", shorter);
  EXPECT_FALSE(db.trajectory_chunk_at("si_6", 1).has_value());
  EXPECT_EQ(json::parse(body_of(api::trajectory_json_pieces(db, "si_6"))), expected_body(shorter));
}

TEST(TrajectoryStore, AFullStoreRefusesAndLeavesNoPartialTrajectory) {
  api::sqlite_store db(":memory:");
  const std::int64_t used = db.used_bytes();
  db.set_max_bytes(used + 200'000);  // about 3 of the 8 chunks below
  const auto in = samples(24, 5000, false);
  EXPECT_THROW(api::store_trajectory(db, "si_7", in), api::store_full);
  EXPECT_FALSE(db.trajectory_chunk_at("si_7", 0).has_value());
  EXPECT_THROW((void)db.create("formations", {{"big", std::string(300'000, 'x')}}),
               api::store_full);
  EXPECT_NO_THROW((void)db.create("formations", {{"small", 1}}));
  db.set_max_bytes(0);
  EXPECT_NO_THROW(api::store_trajectory(db, "si_7", in));
}

TEST(TrajectoryStore, AWriterStoresEachChunkOnceItIsFull) {
  api::sqlite_store db(":memory:");
  const auto in = samples(10, 5000, false);  // 3 samples a chunk
  api::trajectory_writer writer(db, "si_8");
  for (std::size_t k = 0; k < 3; ++k) writer.append(in[k]);
  EXPECT_TRUE(db.trajectory_chunk_at("si_8", 0).has_value());  // before finish()
  EXPECT_FALSE(db.trajectory_chunk_at("si_8", 1).has_value());
  for (std::size_t k = 3; k < in.size(); ++k) writer.append(in[k]);
  EXPECT_TRUE(db.trajectory_chunk_at("si_8", 2).has_value());
  EXPECT_FALSE(db.trajectory_chunk_at("si_8", 3).has_value());  // one sample waits
  writer.finish();
  EXPECT_EQ(json::parse(body_of(api::trajectory_json_pieces(db, "si_8"))), expected_body(in));
  writer.abandon();
  EXPECT_FALSE(db.trajectory_chunk_at("si_8", 0).has_value());
}

// A database as schema 2 left it: documents, and one trajectory text each.
void write_schema_2(const std::string& path, const std::string& trajectory) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  const std::string sql =
      "CREATE TABLE resources (seq INTEGER PRIMARY KEY AUTOINCREMENT, kind TEXT NOT NULL,"
      " id TEXT NOT NULL UNIQUE, body TEXT NOT NULL, status TEXT);"
      "CREATE INDEX resources_by_kind ON resources(kind, seq);"
      "CREATE INDEX resources_by_status ON resources(kind, status);"
      "CREATE TABLE blobs (id TEXT PRIMARY KEY, data BLOB NOT NULL);"
      "CREATE TABLE write_probe (id INTEGER PRIMARY KEY, at INTEGER NOT NULL);"
      "INSERT INTO resources(kind, id, body, status) VALUES"
      " ('simulations', 'si_old', '{\"status\":\"completed\"}', 'completed'),"
      " ('simulations', 'si_bad', '{\"status\":\"completed\"}', 'completed'),"
      " ('transforms', 'tr_old', '{\"kind\":\"jacobi\",\"n\":3}', NULL);"
      "INSERT INTO blobs VALUES ('si_old', '" +
      trajectory +
      "'), ('si_bad', '{\"t\":');"
      "PRAGMA user_version = 2;";
  char* error = nullptr;
  EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &error), SQLITE_OK)
      << (error ? error : "");
  sqlite3_free(error);
  sqlite3_close(db);
}

TEST(TrajectoryStore, SchemaTwoTrajectoriesAreReadableAfterTheUpgrade) {
  const auto dir = std::filesystem::temp_directory_path() / "formation-trajectory-upgrade";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "formation.sqlite").string();
  const auto in = samples(3, 2, true);
  write_schema_2(path, expected_body(in).dump());
  {
    api::sqlite_store db(path);
    EXPECT_EQ(json::parse(body_of(api::trajectory_json_pieces(db, "si_old"))), expected_body(in));
    EXPECT_FALSE(db.trajectory_chunk_at("si_bad", 0).has_value());  // unreadable: dropped
    EXPECT_EQ(db.get("simulations", "si_bad"), json({{"status", "completed"}}));
    EXPECT_TRUE(db.list("transforms", 10).items.empty());  // no summary yet
    const auto unreadable = db.fill_summaries("transforms", [](const json& doc) {
      return std::optional<json>(json{{"n", doc.at("n")}});
    });
    EXPECT_TRUE(unreadable.empty());
    const api::store::page listed = db.list("transforms", 10);
    ASSERT_EQ(listed.items.size(), 1u);
    EXPECT_EQ(listed.items[0].second, json({{"n", 3}}));
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
