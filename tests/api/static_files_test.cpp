// The viewer's files at "/": content types, revalidation, and nothing
// outside the root, however the path is spelled.
#include "formation/api/static_files.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "api/api_test_support.hpp"

namespace {

using namespace formation;
using formation::test::header;
namespace fs = std::filesystem;

void write(const fs::path& file, const std::string& text) {
  fs::create_directories(file.parent_path());
  std::ofstream(file, std::ios::binary) << text;
}

// <tmp>/site/{index.html, app.js, style.css, docs/index.html, .hidden,
// escape -> ../secret.txt} and <tmp>/secret.txt beside the root.
class StaticFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    std::mt19937_64 random(std::random_device{}());
    base_ = fs::temp_directory_path() / ("formation-static-" + std::to_string(random()));
    root_ = base_ / "site";
    write(root_ / "index.html", "<!doctype html><title>viewer</title>");
    write(root_ / "app.js", "export const answer = 42;\n");
    write(root_ / "style.css", "body { margin: 0 }\n");
    write(root_ / "docs" / "index.html", "<p>docs</p>");
    write(root_ / ".hidden", "dot file");
    write(base_ / "secret.txt", "not for the web");
    fs::create_symlink(base_ / "secret.txt", root_ / "escape");
  }
  void TearDown() override { fs::remove_all(base_); }

  [[nodiscard]] api::response get(const std::string& target, const std::string& etag = "") const {
    api::request r{"GET", target, "", "", etag};
    try {
      return api::static_files(root_).serve(r);
    } catch (const api::api_error& e) {
      api::response out;
      out.status = e.status();
      return out;
    }
  }

  fs::path base_, root_;
};

TEST_F(StaticFiles, ServesFilesWithTheirContentTypes) {
  const api::response index = get("/");
  EXPECT_EQ(index.status, 200);
  EXPECT_EQ(index.body, "<!doctype html><title>viewer</title>");
  EXPECT_EQ(index.content_type, "text/html; charset=utf-8");
  EXPECT_EQ(get("/index.html").body, index.body);
  EXPECT_EQ(get("/app.js").content_type, "text/javascript; charset=utf-8");
  EXPECT_EQ(get("/app.js?v=2").body, "export const answer = 42;\n");  // the query is not the path
  EXPECT_EQ(get("/style.css").content_type, "text/css; charset=utf-8");
  EXPECT_EQ(get("/docs").body, "<p>docs</p>");
  EXPECT_EQ(get("/docs/").body, "<p>docs</p>");
  EXPECT_EQ(get("/%61pp.js").status, 200);  // percent-encoded letters are letters
  EXPECT_EQ(get("/nope.js").status, 404);
  EXPECT_EQ(api::content_type_of("x.svg"), "image/svg+xml");
  EXPECT_EQ(api::content_type_of("x.bin"), "application/octet-stream");
  EXPECT_EQ(header(index, "Cache-Control"), "no-cache");
  EXPECT_EQ(header(index, "X-Content-Type-Options"), "nosniff");
}

TEST_F(StaticFiles, NothingOutsideTheRootIsReachable) {
  for (const std::string& target : std::vector<std::string>{
           "/../secret.txt", "/%2e%2e/secret.txt", "/%2E%2E/secret.txt", "/..%2fsecret.txt",
           "/docs/../../secret.txt", "/docs/%2e%2e/%2e%2e/secret.txt", "/..%5csecret.txt",
           "/.hidden", "/./index.html", "/escape", "/app.js%00.html", "//etc/passwd",
           "/" + (base_ / "secret.txt").string()}) {
    EXPECT_EQ(get(target).status, 404) << target;
  }
}

TEST_F(StaticFiles, RevalidationAnswers304UntilTheFileChanges) {
  const api::response first = get("/app.js");
  const std::string etag = header(first, "ETag");
  ASSERT_FALSE(etag.empty());
  EXPECT_EQ(etag.front(), '"');
  EXPECT_EQ(header(get("/app.js"), "ETag"), etag);
  EXPECT_NE(header(get("/style.css"), "ETag"), etag);

  const api::response same = get("/app.js", etag);
  EXPECT_EQ(same.status, 304);
  EXPECT_TRUE(same.body.empty());
  EXPECT_EQ(header(same, "ETag"), etag);
  EXPECT_EQ(get("/app.js", "\"other\", W/" + etag).status, 304);
  EXPECT_EQ(get("/app.js", "*").status, 304);
  EXPECT_EQ(get("/app.js", "\"other\"").status, 200);

  write(root_ / "app.js", "export const answer = 43;\n");  // same size, other bytes
  const api::response changed = get("/app.js", etag);
  EXPECT_EQ(changed.status, 200);
  EXPECT_NE(header(changed, "ETag"), etag);
}

TEST_F(StaticFiles, TheServiceFallsBackToThemOutsideTheApiOnly) {
  test::api_client c;
  c.service.serve_files(root_);
  EXPECT_EQ(c.get("/").status, 200);
  EXPECT_EQ(c.get("/app.js").content_type, "text/javascript; charset=utf-8");
  EXPECT_EQ(c.get("/healthz").content_type, "application/json");  // routes first
  const api::response unknown_api = c.get("/api/v1/nothing");
  EXPECT_EQ(unknown_api.status, 404);
  EXPECT_NE(unknown_api.body.find("no route"), std::string::npos);
  EXPECT_EQ(c.get("/missing.html").status, 404);
  EXPECT_EQ(c.get("/missing.html").content_type, "application/problem+json");
  EXPECT_EQ(c.call("POST", "/index.html", "{}").status, 404);  // files are read-only
  EXPECT_EQ(c.call("DELETE", "/healthz").status, 405);
  EXPECT_EQ(c.service.routes().route_of({"GET", "/app.js", "", ""}).pattern,
            api::router::static_route);
  EXPECT_EQ(c.service.routes().route_of({"GET", "/api/v1/x", "", ""}).pattern, "");
  EXPECT_THROW(c.service.serve_files(base_ / "nowhere"), std::invalid_argument);
}

}  // namespace
