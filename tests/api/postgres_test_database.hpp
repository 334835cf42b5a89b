#pragma once
// A database of its own for one test, on the throw-away PostgreSQL cluster
// that the ctest fixture started (deploy/postgres_cluster.sh): created by
// the constructor, dropped by the destructor, its URL given to the code
// under test. The cluster's URL is read from the file that
// $FORMATION_TEST_POSTGRES_URL_FILE names; without it the constructor
// throws, saying how to start one.
#include <string>

namespace formation::testing {

class postgres_test_database {
 public:
  postgres_test_database();
  ~postgres_test_database();
  postgres_test_database(const postgres_test_database&) = delete;
  postgres_test_database& operator=(const postgres_test_database&) = delete;

  [[nodiscard]] const std::string& url() const { return url_; }
  // Runs one statement as the cluster's superuser, on this database; the
  // first column of the first row, or "" when there is none.
  std::string execute(const std::string& sql) const;

 private:
  std::string cluster_url_;  // the cluster's "postgres" database
  std::string name_;
  std::string url_;
};

}  // namespace formation::testing
