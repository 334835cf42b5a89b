#include "postgres_test_database.hpp"

#include <libpq-fe.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <fstream>
#include <random>
#include <stdexcept>

namespace formation::testing {
namespace {

std::string cluster_url() {
  const char* file = std::getenv("FORMATION_TEST_POSTGRES_URL_FILE");
  if (file == nullptr) {
    throw std::runtime_error(
        "FORMATION_TEST_POSTGRES_URL_FILE is not set: run these tests through ctest, whose "
        "fixture starts a cluster (deploy/postgres_cluster.sh start DIR, then point the variable "
        "at DIR/url)");
  }
  std::ifstream in(file);
  std::string url;
  if (!std::getline(in, url) || url.empty()) {
    throw std::runtime_error(std::string("no PostgreSQL URL in ") + file);
  }
  return url;
}

// The URL of another database of the same cluster.
std::string with_database(const std::string& url, const std::string& name) {
  const std::size_t slash = url.rfind('/');
  return url.substr(0, slash + 1) + name;
}

std::string run(const std::string& url, const std::string& sql) {
  PGconn* c = PQconnectdb(url.c_str());
  if (PQstatus(c) != CONNECTION_OK) {
    const std::string message = PQerrorMessage(c);
    PQfinish(c);
    throw std::runtime_error("cannot connect to " + url + ": " + message);
  }
  PGresult* r = PQexec(c, sql.c_str());
  const ExecStatusType status = PQresultStatus(r);
  std::string out;
  if (status == PGRES_TUPLES_OK && PQntuples(r) > 0) out = PQgetvalue(r, 0, 0);
  const std::string message = PQresultErrorMessage(r);
  PQclear(r);
  PQfinish(c);
  if (status != PGRES_COMMAND_OK && status != PGRES_TUPLES_OK) {
    throw std::runtime_error("postgresql (" + sql + "): " + message);
  }
  return out;
}

std::string fresh_name() {
  static std::atomic<int> counter{0};
  std::mt19937_64 random(std::random_device{}());
  return "formation_test_" + std::to_string(getpid()) + "_" + std::to_string(counter++) + "_" +
         std::to_string(random() % 1000000);
}

}  // namespace

postgres_test_database::postgres_test_database()
    : cluster_url_(cluster_url()), name_(fresh_name()), url_(with_database(cluster_url_, name_)) {
  run(cluster_url_, "CREATE DATABASE " + name_);
}

postgres_test_database::~postgres_test_database() {
  try {
    run(cluster_url_, "DROP DATABASE IF EXISTS " + name_ + " WITH (FORCE)");
  } catch (const std::exception&) {  // the cluster's own stop removes it with the rest
  }
}

std::string postgres_test_database::execute(const std::string& sql) const { return run(url_, sql); }

}  // namespace formation::testing
