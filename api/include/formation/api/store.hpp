#pragma once
// Persistence of the API's resources, on one of two engines (sqlite_store.hpp,
// postgres_store.hpp): each resource is a JSON document under a kind
// ("transforms", "stabilizers", …) and a server-made id, with an optional
// small summary beside it that listings read instead of the document. A
// simulation's trajectory is kept apart, in chunks of consecutive samples,
// so that nothing ever holds a whole trajectory's text. A write returns only
// after its commit. Every engine is safe from any number of threads, and
// ids are unique across servers that share one database.
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace formation::api {

// A write refused because the database would grow past its limit
// (store::set_max_bytes); the API answers it with 507.
class store_full : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Consecutive samples of a stored trajectory: each member is the inner text
// of that column's JSON array over those samples ("0,0.1,0.2" for t, "[[0,
// 1],[2,3]],[[…]]" for z), so that the columns of every chunk joined by commas
// are the whole trajectory's arrays. velocity is empty for single integrators.
struct trajectory_chunk {
  std::string t, z, xi, velocity, error, min_distance;
  [[nodiscard]] std::size_t bytes() const noexcept {
    return t.size() + z.size() + xi.size() + velocity.size() + error.size() + min_distance.size();
  }
};

class store {
 public:
  store() = default;
  virtual ~store() = default;
  store(const store&) = delete;
  store& operator=(const store&) = delete;

  // When a write must be on disk: as its commit returns (every write the
  // API answers for), or with the next commit that waits for the disk, or
  // sync(). The latter is for a document that only says a run has started:
  // a crash of the machine before then loses it, a crash of the server does
  // not, and the run's end or its 202 syncs it.
  enum class durability { at_commit, with_next_sync };

  // Stores body under a new id, which is returned (and not inside body),
  // with the summary that list() gives for it. store_full when the limit is
  // reached.
  virtual std::string create(const std::string& kind, const nlohmann::json& body,
                             const std::optional<nlohmann::json>& summary = std::nullopt,
                             durability when = durability::at_commit) = 0;
  // Every commit so far is on disk when it returns.
  virtual void sync() = 0;
  virtual void replace(const std::string& kind, const std::string& id,
                       const nlohmann::json& body) = 0;
  [[nodiscard]] std::optional<nlohmann::json> get(const std::string& kind, const std::string& id);
  // The document's text as stored (JSON, unless the row was damaged).
  [[nodiscard]] virtual std::optional<std::string> get_text(const std::string& kind,
                                                            const std::string& id) = 0;
  // The document, its summary, its trajectory, its lease and its sweep
  // runs, in one transaction.
  virtual bool remove(const std::string& kind, const std::string& id) = 0;
  // A document whose status a start-up or a lease's end changed, and the
  // ids of those that could not be read (left as they were, never a failure).
  struct status_change {
    int changed = 0;
    std::vector<std::string> unreadable;
  };

  // Runs in progress and the servers that compute them (docs/deployment.md,
  // "Runs across replicas"). A running document is created with a lease: its
  // holder's name and an expiry, measured by the database's own clock so
  // that the servers' clocks need not agree. The holder renews it with the
  // run's progress; any server may ask it to stop; a lease left to expire
  // means its holder is gone.
  struct lease {
    std::string owner;
    double seconds = 10.0;
  };
  // create() with durability::with_next_sync, and the lease taken, in one
  // transaction: no server ever sees the running document without its lease.
  virtual std::string create_run(const std::string& kind, const nlohmann::json& body,
                                 const lease& holder) = 0;
  struct run_progress {
    std::string id;
    double progress = 0.0;
  };
  struct renewal {
    std::vector<std::string> cancel_requested;  // runs some server asked to stop
    std::vector<std::string> lost;              // runs whose lease is no longer holder's
  };
  // Extends holder's leases of `runs` by holder.seconds from now and stores
  // their progress, in one transaction.
  virtual renewal renew_leases(const lease& holder, const std::vector<run_progress>& runs) = 0;
  struct lease_state {
    std::string owner;
    double progress = 0.0;
    bool cancel_requested = false;
    bool expired = false;
  };
  [[nodiscard]] virtual std::optional<lease_state> lease_of(const std::string& id) = 0;
  // Marks the run's lease as asked to stop; false when it has no lease.
  virtual bool request_cancel(const std::string& id) = 0;
  // The run has ended and its final document is stored: owner's lease goes.
  virtual void release_lease(const std::string& id, const std::string& owner) = 0;
  // Every "running" document of kind that no server computes any longer
  // becomes "interrupted" with the given detail, and its lease goes, in one
  // transaction: those without a lease, those whose lease expired, and
  // (non-empty restarting_owner) those of a server of that name, which is
  // starting and so computes nothing yet.
  virtual status_change interrupt_abandoned_runs(const std::string& kind, const std::string& detail,
                                                 const std::string& restarting_owner) = 0;

  // Sweeps (docs/deployment.md, "Sweeps"): a queue of runs, each a
  // (sweep id, run index), that any server sharing the database claims,
  // computes and records. A claim is a lease of holder.seconds; a claim
  // whose lease expired is claimed again, with the next attempt number, and
  // only the holder of a run's latest attempt can record its result, so a
  // run computed twice is recorded once.
  //
  // The sweep's document and its `runs` queued runs, in one transaction.
  virtual std::string create_sweep(const nlohmann::json& body, const nlohmann::json& summary,
                                   std::int64_t runs) = 0;
  struct sweep_claim {
    std::string sweep_id;
    std::int64_t index = 0;
    std::int64_t attempt = 0;
  };
  // The first queued run (oldest sweep first, then by index), or one whose
  // claim expired; nullopt when there is none. Never one another server
  // holds: concurrent claims get different runs.
  virtual std::optional<sweep_claim> claim_sweep_run(const lease& holder) = 0;
  // Extends holder's claims by holder.seconds (a long run's).
  virtual void renew_sweep_runs(const lease& holder, const std::vector<sweep_claim>& claims) = 0;
  // Records the claimed run's result: false (nothing written) when the
  // claim is no longer holder's latest, or the sweep was removed.
  virtual bool complete_sweep_run(const sweep_claim& claim, const std::string& owner,
                                  const nlohmann::json& result) = 0;
  struct sweep_counts {
    std::int64_t queued = 0, claimed = 0, done = 0, cancelled = 0;
  };
  [[nodiscard]] virtual sweep_counts count_sweep_runs(const std::string& sweep_id) = 0;
  // Up to limit recorded results with an index above `after` (-1: from the
  // first), by index.
  [[nodiscard]] virtual std::vector<std::pair<std::int64_t, nlohmann::json>> sweep_results(
      const std::string& sweep_id, std::int64_t after, int limit) = 0;
  // Whether wait_for_queued_sweeps hears of sweeps that other servers queue.
  [[nodiscard]] virtual bool announces_sweeps() const noexcept { return false; }
  // Waits up to `seconds` for a sweep to be queued by any server sharing
  // the database: whether one was (announces_sweeps() engines; the others
  // return false at once).
  virtual bool wait_for_queued_sweeps(double seconds) { return (void)seconds, false; }
  // The sweep's queued runs are cancelled (claimed ones finish); their
  // number is returned.
  virtual std::int64_t cancel_sweep_runs(const std::string& sweep_id) = 0;

  struct page {
    std::vector<std::pair<std::string, nlohmann::json>> items;  // (id, summary), oldest first
    std::optional<std::string> next;                            // cursor of the next page
  };
  // Up to limit items created after the cursor (a previous page's next),
  // read from their summaries: documents are not read. An item without a
  // readable summary is left out.
  [[nodiscard]] virtual page list(const std::string& kind, int limit,
                                  const std::string& after = "") = 0;
  // The ids of up to limit documents of kind, oldest first.
  [[nodiscard]] virtual std::vector<std::string> ids(const std::string& kind, int limit) = 0;
  using document_fn = std::function<std::optional<nlohmann::json>(const nlohmann::json&)>;
  // Gives every document of kind that has no summary the one summarize
  // returns for it (nullopt: none), for documents stored before summaries
  // were kept. Unreadable documents are passed over; their ids are returned.
  virtual std::vector<std::string> fill_summaries(const std::string& kind,
                                                  const document_fn& summarize) = 0;
  // Replaces every document of kind for which upgrade returns a new body
  // (nullopt: keep it), one document held at a time, each replacement
  // committed on its own so that a crash midway leaves every document whole.
  // Unreadable documents are passed over; their ids are returned.
  virtual std::vector<std::string> upgrade_documents(const std::string& kind,
                                                     const document_fn& upgrade) = 0;

  // A committed write to a table of its own: nullopt when it worked, else
  // why not (disk full, read-only file, locked, the database unreachable).
  [[nodiscard]] virtual std::optional<std::string> probe_write() = 0;

  // Chunk number `index` (0, 1, …) of id's trajectory, committed on its
  // own: a trajectory is written a chunk at a time, so that only one is
  // held. store_full when the limit is reached.
  virtual void put_trajectory_chunk(const std::string& id, std::int64_t index,
                                    const trajectory_chunk& chunk) = 0;
  // nullopt past the last chunk, or when there is no trajectory.
  [[nodiscard]] virtual std::optional<trajectory_chunk> trajectory_chunk_at(const std::string& id,
                                                                            std::int64_t index) = 0;
  // One column of that chunk ("t", "z", "xi", "velocity", "error" or
  // "min_distance"; std::invalid_argument for another name).
  [[nodiscard]] virtual std::optional<std::string> trajectory_column_at(
      const std::string& id, std::int64_t index, const std::string& column) = 0;
  virtual void remove_trajectory(const std::string& id) = 0;
  // The last chunk of id's trajectory and the document that says how its
  // run ended, in one transaction: one commit to wait for, and no reader
  // sees the one without the other. store_full (nothing written) when the
  // chunk would pass the limit.
  virtual void replace_with_last_chunk(const std::string& kind, const std::string& id,
                                       const nlohmann::json& body, std::int64_t index,
                                       const trajectory_chunk& chunk) = 0;

  // Writes that would grow the database past max_bytes (documents and
  // trajectories alike, as the engine counts them) throw store_full; 0: no
  // limit. Status changes of existing documents are never refused, so that
  // a run can always record how it ended.
  void set_max_bytes(std::int64_t max_bytes) noexcept { max_bytes_ = max_bytes; }
  [[nodiscard]] virtual std::int64_t used_bytes() = 0;

  // The schema both engines migrate to (their migrations: sqlite_store.cpp,
  // postgres_store.cpp).
  static constexpr int schema_version = 4;

 protected:
  [[nodiscard]] std::int64_t max_bytes() const noexcept { return max_bytes_; }
  // store_full unless `bytes` more fit beside the `used` ones.
  void check_room(std::int64_t used, std::size_t bytes) const;

 private:
  std::atomic<std::int64_t> max_bytes_ = 0;
};

// The store a --database location names: a postgresql:// (or postgres://)
// URL, or else the path of a SQLite file (":memory:" for tests).
std::unique_ptr<store> open_store(const std::string& location);

}  // namespace formation::api
