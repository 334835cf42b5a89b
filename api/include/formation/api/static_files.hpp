#pragma once
// The browser viewer (clients/web) served at "/": GET of a file
// under one directory, with its content type, an ETag and Cache-Control:
// no-cache (the names carry no version, so a browser revalidates each time
// and gets 304 while the file is unchanged). Nothing outside the directory
// is reachable: "..", "." and hidden segments are refused after
// percent-decoding, and the resolved path (symlinks followed) must still lie
// under the root.
#include <filesystem>
#include <string>

#include "formation/api/http_types.hpp"

namespace formation::api {

class static_files {
 public:
  // Throws std::invalid_argument when root is not a directory.
  explicit static_files(const std::filesystem::path& root);

  // The file `r.target` names ("/" and directories: their index.html), or a
  // 404 problem; 304 when r.if_none_match carries the file's ETag.
  [[nodiscard]] response serve(const request& r) const;

  [[nodiscard]] const std::filesystem::path& root() const noexcept { return root_; }

 private:
  std::filesystem::path root_;  // canonical
};

// "text/javascript; charset=utf-8" for "app.js", …; application/octet-stream
// for what it does not know.
[[nodiscard]] std::string content_type_of(const std::filesystem::path& file);

}  // namespace formation::api
