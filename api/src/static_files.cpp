#include "formation/api/static_files.hpp"

#include <array>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <sstream>
#include <stdexcept>
#include <system_error>
#include <utility>

#include "formation/api/problem.hpp"

namespace formation::api {
namespace fs = std::filesystem;
namespace {

// The request path's segments, decoded, or nothing when one of them could
// leave the root or name a hidden file.
std::optional<fs::path> relative_path_of(const std::string& path) {
  const std::string decoded = percent_decode(path, false);
  if (decoded.empty() || decoded.front() != '/') return std::nullopt;
  if (decoded.find('\0') != std::string::npos || decoded.find('\\') != std::string::npos) {
    return std::nullopt;
  }
  fs::path out;
  std::size_t start = 1;
  while (start <= decoded.size()) {
    const std::size_t slash = decoded.find('/', start);
    const std::size_t end = slash == std::string::npos ? decoded.size() : slash;
    const std::string segment = decoded.substr(start, end - start);
    if (!segment.empty()) {
      if (segment.front() == '.') return std::nullopt;  // "..", "." and dot files
      out /= segment;
    }
    if (slash == std::string::npos) break;
    start = slash + 1;
  }
  return out;
}

bool is_under(const fs::path& file, const fs::path& root) {
  auto f = file.begin();
  for (auto r = root.begin(); r != root.end(); ++r, ++f) {
    if (f == file.end() || *f != *r) return false;
  }
  return true;
}

// A strong validator: FNV-1a of the bytes, with the size.
std::string etag_of(const std::string& bytes) {
  std::uint64_t hash = 14695981039346656037ULL;
  for (const char c : bytes) {
    hash ^= static_cast<unsigned char>(c);
    hash *= 1099511628211ULL;
  }
  std::ostringstream out;
  out << '"' << std::hex << bytes.size() << '-' << hash << '"';
  return out.str();
}

// If-None-Match: "*" or a list of (possibly weak) tags.
bool matches(const std::string& if_none_match, const std::string& etag) {
  if (if_none_match.empty()) return false;
  if (if_none_match == "*") return true;
  std::size_t start = 0;
  while (start < if_none_match.size()) {
    std::size_t comma = if_none_match.find(',', start);
    if (comma == std::string::npos) comma = if_none_match.size();
    std::string tag = if_none_match.substr(start, comma - start);
    const auto first = tag.find_first_not_of(" \t");
    const auto last = tag.find_last_not_of(" \t");
    tag = first == std::string::npos ? "" : tag.substr(first, last - first + 1);
    if (tag.rfind("W/", 0) == 0) tag.erase(0, 2);
    if (tag == etag) return true;
    start = comma + 1;
  }
  return false;
}

}  // namespace

std::string content_type_of(const fs::path& file) {
  static const std::array<std::pair<const char*, const char*>, 12> known{{
      {".html", "text/html; charset=utf-8"},
      {".js", "text/javascript; charset=utf-8"},
      {".mjs", "text/javascript; charset=utf-8"},
      {".css", "text/css; charset=utf-8"},
      {".json", "application/json"},
      {".svg", "image/svg+xml"},
      {".png", "image/png"},
      {".ico", "image/x-icon"},
      {".txt", "text/plain; charset=utf-8"},
      {".md", "text/markdown; charset=utf-8"},
      {".woff2", "font/woff2"},
      {".map", "application/json"},
  }};
  const std::string extension = file.extension().string();
  for (const auto& [ext, type] : known) {
    if (extension == ext) return type;
  }
  return "application/octet-stream";
}

static_files::static_files(const fs::path& root) {
  std::error_code error;
  if (!fs::is_directory(root, error)) {
    throw std::invalid_argument("the web root " + root.string() + " is not a directory");
  }
  root_ = fs::canonical(root);
}

response static_files::serve(const request& r) const {
  const std::string path = split(r.target).path;
  const std::optional<fs::path> relative = relative_path_of(path);
  if (!relative) throw not_found("no file " + path);
  std::error_code error;
  fs::path file = root_ / *relative;
  if (fs::is_directory(file, error)) file /= "index.html";
  const fs::path resolved = fs::weakly_canonical(file, error);
  if (error || !is_under(resolved, root_) || !fs::is_regular_file(resolved, error)) {
    throw not_found("no file " + path);
  }
  std::ifstream in(resolved, std::ios::binary);
  if (!in) throw not_found("no file " + path);
  std::string bytes{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};

  response out;
  const std::string etag = etag_of(bytes);
  out.headers.emplace_back("ETag", etag);
  out.headers.emplace_back("Cache-Control", "no-cache");
  out.headers.emplace_back("X-Content-Type-Options", "nosniff");
  if (matches(r.if_none_match, etag)) {
    out.status = 304;
    out.content_type.clear();
    return out;
  }
  out.content_type = content_type_of(resolved);
  out.body = std::move(bytes);
  return out;
}

}  // namespace formation::api
