// A problem copied out of an exception shares nothing with it: a stream's
// error is made on a worker thread, in a catch block, and read on a socket
// thread while the worker is still ending that catch block. With the detail
// in std::runtime_error (libstdc++'s copies share one reference-counted
// text) the exception freed the text that the copy had read, synchronized
// only by an atomic count inside libstdc++ that ThreadSanitizer cannot see.
// The check bites in the ThreadSanitizer tree (label tsan).
#include "formation/api/problem.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <future>
#include <string>
#include <thread>

namespace {

using formation::api::api_error;

TEST(Problem, ACopyReadOnAnotherThreadSharesNothingWithTheException) {
  const std::string detail(100, 'd');
  std::promise<api_error> handed;
  std::future<api_error> problem = handed.get_future();
  std::thread worker([&] {
    try {
      throw api_error(400, "malformed-request", "Bad Request", detail);
    } catch (...) {
      handed.set_value(formation::api::current_problem());
      // The exception ends with this block, after the copy's reader.
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  });
  {
    const api_error copy = problem.get();
    EXPECT_EQ(std::string(copy.what()), detail);
    EXPECT_EQ(copy.status(), 400);
  }
  worker.join();
}

TEST(Problem, TheDetailIsWhat) {
  const api_error e(404, "not-found", "Not Found", "no transform tr_1");
  EXPECT_STREQ(e.what(), "no transform tr_1");
  const std::exception& general = e;
  EXPECT_STREQ(general.what(), "no transform tr_1");
}

}  // namespace
