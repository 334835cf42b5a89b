#pragma once
// The fixture of the tests that run on both store engines: SQLite (a file of
// the test's own) and PostgreSQL (a database of the test's own on the
// fixture's cluster). Two stores opened on one database stand for two
// servers sharing it.
#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "formation/api/store.hpp"
#include "postgres_test_database.hpp"
#include "support/scratch_directory.hpp"

namespace formation::testing {

using formation::api::store;

// One database for the test, and the stores opened on it.
class database {
 public:
  virtual ~database() = default;
  [[nodiscard]] virtual std::string location() const = 0;
  [[nodiscard]] std::unique_ptr<store> open() const {
    return formation::api::open_store(location());
  }
};

class sqlite_database final : public database {
 public:
  [[nodiscard]] std::string location() const override {
    return (dir_.path() / "formation.sqlite").string();
  }

 private:
  formation::test::scratch_directory dir_{"formation-engines"};
};

class postgres_database final : public database {
 public:
  [[nodiscard]] std::string location() const override { return db_.url(); }

 private:
  formation::testing::postgres_test_database db_;
};

class StoreEngine : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    if (GetParam() == "sqlite") {
      database_ = std::make_unique<sqlite_database>();
    } else {
      database_ = std::make_unique<postgres_database>();
    }
    db_ = database_->open();
  }
  void TearDown() override {
    db_.reset();
    database_.reset();
  }

  std::unique_ptr<database> database_;
  std::unique_ptr<store> db_;
};

// The engines, for INSTANTIATE_TEST_SUITE_P: "sqlite" and "postgresql".
inline const auto store_engines = ::testing::Values("sqlite", "postgresql");
inline std::string engine_name(const ::testing::TestParamInfo<std::string>& engine) {
  return engine.param;
}

}  // namespace formation::testing
