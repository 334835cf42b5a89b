// The job registry: jobs run concurrently, each on a thread of its own; a
// thread that has finished waits for the next job, so that short jobs one
// after another reuse it; cancellation reaches running jobs, join_all
// waits for them, and the destructor ends every thread.
#include "formation/api/simulation_jobs.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <future>
#include <set>
#include <thread>
#include <vector>

namespace {

using formation::api::simulation_jobs;
using namespace std::chrono_literals;

TEST(SimulationJobs, JobsOneAfterAnotherReuseOneThread) {
  simulation_jobs jobs;
  std::set<std::thread::id> ran_on;
  for (int k = 0; k < 20; ++k) {
    std::thread::id on;
    auto j = jobs.start("job" + std::to_string(k),
                        [&on](simulation_jobs::job&) { on = std::this_thread::get_id(); });
    j->finished.wait();
    ran_on.insert(on);
    EXPECT_NE(on, std::this_thread::get_id());
  }
  EXPECT_EQ(ran_on.size(), 1U);
}

// Jobs that run at the same time each have a thread: none waits for another.
TEST(SimulationJobs, JobsRunningAtOnceEachHaveAThread) {
  simulation_jobs jobs;
  constexpr int count = simulation_jobs::max_idle + 4;
  std::promise<void> release;
  const std::shared_future<void> released = release.get_future().share();
  std::atomic<int> started{0};
  std::vector<std::shared_ptr<simulation_jobs::job>> running;
  for (int k = 0; k < count; ++k) {
    running.push_back(jobs.start("job" + std::to_string(k), [&](simulation_jobs::job&) {
      ++started;
      released.wait();
    }));
  }
  const auto give_up = std::chrono::steady_clock::now() + 10s;
  while (started < count && std::chrono::steady_clock::now() < give_up) std::this_thread::yield();
  EXPECT_EQ(started.load(), count) << "every job runs before any has finished";
  release.set_value();
  jobs.join_all();
  for (const auto& j : running) {
    EXPECT_EQ(j->finished.wait_for(0s), std::future_status::ready);
  }
  EXPECT_EQ(jobs.find("job0"), nullptr);  // finished jobs are not found
}

TEST(SimulationJobs, CancelReachesRunningJobsAndJoinWaitsForThem) {
  simulation_jobs jobs;
  std::atomic<int> saw_cancel{0};
  for (int k = 0; k < 3; ++k) {
    (void)jobs.start("job" + std::to_string(k), [&saw_cancel](simulation_jobs::job& j) {
      while (!j.cancel) std::this_thread::yield();
      ++saw_cancel;
    });
  }
  ASSERT_NE(jobs.find("job1"), nullptr);
  jobs.cancel_all_and_join();
  EXPECT_EQ(saw_cancel.load(), 3);
  EXPECT_EQ(jobs.find("job1"), nullptr);
  // the registry works on after a cancel
  auto again = jobs.start("again", [](simulation_jobs::job&) {});
  EXPECT_EQ(again->finished.wait_for(10s), std::future_status::ready);
}

TEST(SimulationJobs, TheDestructorStopsRunningJobsAsAShutdown) {
  std::atomic<bool> stopped_by_server{false};
  {
    simulation_jobs jobs;
    (void)jobs.start("long", [&](simulation_jobs::job& j) {
      while (!j.cancel) std::this_thread::yield();
      stopped_by_server = j.stopped_by_server();
    });
  }
  EXPECT_TRUE(stopped_by_server);
}

}  // namespace
