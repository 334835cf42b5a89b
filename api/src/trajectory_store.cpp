#include "formation/api/trajectory_store.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include "formation/api/json_text.hpp"

namespace formation::api {
namespace {

using sample = core::simulation_sample;

using json = nlohmann::json;

json array_of(const std::string& inner) { return json::parse("[" + inner + "]"); }

double number_or(const json& value, double otherwise) {
  return value.is_number() ? value.get<double>() : otherwise;
}

// [[re, im], …], a non-finite number (stored as null) read as NaN.
core::cvector complex_vector(const json& values) {
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  core::cvector out(static_cast<Eigen::Index>(values.size()));
  for (std::size_t i = 0; i < values.size(); ++i) {
    const json& c = values[i];
    const bool pair = c.is_array() && c.size() == 2;
    out[static_cast<Eigen::Index>(i)] =
        pair ? core::complex(number_or(c[0], nan), number_or(c[1], nan)) : core::complex(nan, nan);
  }
  return out;
}

// A CSV field: the shortest text of a finite number, empty otherwise.
void append_field(std::string& out, double value) {
  out += ',';
  if (std::isfinite(value)) text::append_number(out, value);
}

std::string csv_of(const std::vector<sample>& samples) {
  std::string out;
  for (const sample& s : samples) {
    for (Eigen::Index i = 0; i < s.z.size(); ++i) {
      text::append_number(out, s.t);
      out += ',';
      text::append_integer(out, static_cast<long>(i));
      append_field(out, s.z[i].real());
      append_field(out, s.z[i].imag());
      append_field(out, s.xi[i].real());
      append_field(out, s.xi[i].imag());
      if (s.velocity.size() > 0) {
        append_field(out, s.velocity[i].real());
        append_field(out, s.velocity[i].imag());
      }
      out += '\n';
    }
  }
  return out;
}

// The JSON body: for each column, its text in every chunk, so that one
// column of one chunk is held at a time.
class json_pieces {
 public:
  json_pieces(store& db, std::string id) : db_(db), id_(std::move(id)) {
    columns_ = {"t", "z", "xi"};
    const std::optional<std::string> velocity = db_.trajectory_column_at(id_, 0, "velocity");
    if (velocity && !velocity->empty()) columns_.push_back("velocity");
    columns_.push_back("error");
    columns_.push_back("min_distance");
  }

  std::optional<std::string> operator()() {
    while (column_ < columns_.size()) {
      const std::string& name = columns_[column_];
      if (!opened_) {
        opened_ = true;
        return std::string(column_ == 0 ? "{\"" : ",\"") + name + "\":[";
      }
      std::optional<std::string> piece = db_.trajectory_column_at(id_, chunk_++, name);
      if (!piece) {  // the column ends
        ++column_;
        chunk_ = 0;
        opened_ = written_ = false;
        return std::string("]");
      }
      if (piece->empty()) continue;
      if (written_) piece->insert(piece->begin(), ',');
      written_ = true;
      return piece;
    }
    if (closed_) return std::nullopt;
    closed_ = true;
    return std::string("}");
  }

 private:
  store& db_;
  std::string id_;
  std::vector<std::string> columns_;
  std::size_t column_ = 0;
  std::int64_t chunk_ = 0;
  bool opened_ = false;
  bool written_ = false;
  bool closed_ = false;
};

// Appends one sample to each column of the chunk.
void append_to(trajectory_chunk& c, const sample& s) {
  const bool first = c.t.empty();
  const auto separate = [first](std::string& column) {
    if (!first) column += ',';
  };
  separate(c.t);
  text::append_number(c.t, s.t);
  separate(c.z);
  text::append_complex_vector(c.z, s.z);
  separate(c.xi);
  text::append_complex_vector(c.xi, s.xi);
  if (s.velocity.size() > 0) {
    separate(c.velocity);
    text::append_complex_vector(c.velocity, s.velocity);
  }
  separate(c.error);
  text::append_number(c.error, s.error);
  separate(c.min_distance);
  text::append_number(c.min_distance, s.min_distance);
}

}  // namespace

long samples_per_chunk(long n) noexcept {
  return std::max<long>(1, chunk_sample_agents / std::max<long>(1, n));
}

trajectory_chunk chunk_of(const std::vector<sample>& samples, std::size_t begin, std::size_t end) {
  trajectory_chunk c;
  for (std::size_t k = begin; k < end; ++k) append_to(c, samples[k]);
  return c;
}

std::vector<sample> samples_of(const trajectory_chunk& chunk) {
  const json t = array_of(chunk.t);
  const json z = array_of(chunk.z);
  const json xi = array_of(chunk.xi);
  const json velocity = array_of(chunk.velocity);
  const json error = array_of(chunk.error);
  const json min_distance = array_of(chunk.min_distance);
  std::vector<sample> out(t.size());
  for (std::size_t k = 0; k < out.size(); ++k) {
    sample& s = out[k];
    s.t = t[k].get<double>();
    s.z = complex_vector(z.at(k));
    s.xi = complex_vector(xi.at(k));
    if (!velocity.empty()) s.velocity = complex_vector(velocity.at(k));
    s.error = number_or(error.at(k), std::numeric_limits<double>::quiet_NaN());
    s.min_distance = number_or(min_distance.at(k), std::numeric_limits<double>::infinity());
  }
  return out;
}

trajectory_writer::trajectory_writer(store& db, std::string id) : db_(db), id_(std::move(id)) {}

void trajectory_writer::append(const sample& s) {
  if (per_chunk_ == 0) {
    db_.remove_trajectory(id_);  // a trajectory begins
    per_chunk_ = static_cast<std::size_t>(samples_per_chunk(static_cast<long>(s.z.size())));
  }
  append_to(pending_, s);
  if (++pending_samples_ >= per_chunk_) flush();
}

void trajectory_writer::finish() {
  if (const std::optional<last_chunk> last = take_last()) {
    db_.put_trajectory_chunk(id_, last->index, last->chunk);
  }
}

std::optional<trajectory_writer::last_chunk> trajectory_writer::take_last() {
  if (per_chunk_ == 0) db_.remove_trajectory(id_);
  if (pending_samples_ == 0 && next_index_ > 0) return std::nullopt;
  last_chunk out{next_index_, std::move(pending_)};
  ++next_index_;
  pending_ = {};
  pending_samples_ = 0;
  return out;
}

void trajectory_writer::abandon() noexcept {
  try {
    db_.remove_trajectory(id_);
  } catch (const std::exception&) {
    // the store fails: what stays is a partial trajectory of a failed run
  }
}

void trajectory_writer::flush() {
  db_.put_trajectory_chunk(id_, next_index_, pending_);
  ++next_index_;
  pending_ = {};
  pending_samples_ = 0;
}

void store_trajectory(store& db, const std::string& id, const std::vector<sample>& samples) {
  trajectory_writer writer(db, id);
  try {
    for (const sample& s : samples) writer.append(s);
    writer.finish();
  } catch (...) {
    writer.abandon();
    throw;
  }
}

bool for_each_chunk(store& db, const std::string& id,
                    const std::function<bool(const std::vector<sample>&)>& each_chunk) {
  for (std::int64_t index = 0;; ++index) {
    const std::optional<trajectory_chunk> chunk = db.trajectory_chunk_at(id, index);
    if (!chunk) return index > 0;
    if (!each_chunk(samples_of(*chunk))) return true;
  }
}

body_pieces trajectory_json_pieces(store& db, std::string id) {
  auto pieces = std::make_shared<json_pieces>(db, std::move(id));
  return [pieces] { return (*pieces)(); };
}

body_pieces trajectory_csv_pieces(store& db, std::string id) {
  auto chunk = std::make_shared<std::int64_t>(-1);  // -1: the header line
  return [&db, id = std::move(id), chunk]() -> std::optional<std::string> {
    while (true) {
      const std::int64_t index = (*chunk)++;
      if (index < 0) {
        const std::optional<std::string> velocity = db.trajectory_column_at(id, 0, "velocity");
        return std::string("t,agent,x,y,xi_re,xi_im") +
               (velocity && !velocity->empty() ? ",vx,vy" : "") + "\n";
      }
      const std::optional<trajectory_chunk> found = db.trajectory_chunk_at(id, index);
      if (!found) return std::nullopt;
      std::string text = csv_of(samples_of(*found));
      if (!text.empty()) return text;
    }
  };
}

}  // namespace formation::api
