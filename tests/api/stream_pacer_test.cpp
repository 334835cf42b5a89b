// The clock of a stream: pacing, pause, stop, interrupt, the fps cap and the
// window of outstanding frames. Only orderings and lower bounds on elapsed
// time are asserted, never that something is fast.
#include "formation/api/stream_pacer.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <future>
#include <thread>

namespace {

namespace st = formation::api::stream;
using verdict = st::pacer::verdict;
using namespace std::chrono_literals;

st::pacer::settings max_speed(long window = 4) { return {std::nullopt, std::nullopt, window, 64}; }

TEST(StreamPacer, AtMaxSpeedTheWindowOfOutstandingFramesHoldsTheProducer) {
  st::pacer p(max_speed(2));
  EXPECT_EQ(p.next(0.0, false), verdict::send);
  p.handed();
  EXPECT_EQ(p.next(0.1, false), verdict::send);
  p.handed();
  std::atomic<bool> returned{false};
  auto third = std::async(std::launch::async, [&] {
    const verdict v = p.next(0.2, false);
    returned = true;
    return v;
  });
  std::this_thread::sleep_for(100ms);
  EXPECT_FALSE(returned) << "two frames outstanding: the producer must wait";
  p.done();  // the reader took one
  EXPECT_EQ(third.get(), verdict::send);
}

TEST(StreamPacer, PauseHoldsTheProducerUntilResume) {
  st::pacer p(max_speed());
  ASSERT_EQ(p.next(0.0, false), verdict::send);
  p.pause();
  EXPECT_TRUE(p.paused());
  std::atomic<bool> returned{false};
  auto next = std::async(std::launch::async, [&] {
    const verdict v = p.next(0.1, false);
    returned = true;
    return v;
  });
  std::this_thread::sleep_for(100ms);
  EXPECT_FALSE(returned);
  p.resume();
  EXPECT_EQ(next.get(), verdict::send);
  EXPECT_EQ(p.last_time(), 0.1);
}

TEST(StreamPacer, StopWakesAPausedProducer) {
  st::pacer p(max_speed());
  ASSERT_EQ(p.next(0.0, false), verdict::send);
  p.pause();
  auto next = std::async(std::launch::async, [&] { return p.next(0.1, false); });
  std::this_thread::sleep_for(20ms);
  p.stop();
  EXPECT_EQ(next.get(), verdict::stopped);
  EXPECT_TRUE(p.stopped());
  EXPECT_EQ(p.next(0.2, false), verdict::stopped);  // and stays stopped
}

TEST(StreamPacer, InterruptEndsOneWaitOnly) {
  st::pacer p(max_speed());
  p.interrupt();
  EXPECT_EQ(p.next(0.0, false), verdict::interrupted);
  EXPECT_EQ(p.next(0.0, false), verdict::send);
}

TEST(StreamPacer, AFiniteSpeedPacesSimulatedTimeOnTheWallClock) {
  st::pacer p({10.0, std::nullopt, 4, 64});  // 10 simulated s per wall s
  const auto begin = std::chrono::steady_clock::now();
  for (int k = 0; k <= 10; ++k) ASSERT_EQ(p.next(0.05 * k, false), verdict::send);
  // 0.5 simulated seconds at speed 10: at least 50 ms of wall time
  EXPECT_GE(std::chrono::steady_clock::now() - begin, 49ms);
}

TEST(StreamPacer, TheFpsCapSkipsSamplesAtAFiniteSpeedButNeverTheLast) {
  // 1000 samples due within 10 ms, at most one frame a second: the first
  // and the last go, everything between is skipped without waiting
  st::pacer p({100.0, 1.0, 4, 64});
  int sent = 0;
  int skipped = 0;
  for (int k = 0; k < 1000; ++k) {
    const verdict v = p.next(0.001 * k, k == 999);
    sent += v == verdict::send;
    skipped += v == verdict::skip;
  }
  EXPECT_EQ(sent, 2);
  EXPECT_EQ(skipped, 998);
}

TEST(StreamPacer, SamplesExactlyOneFrameApartAreAllSent) {
  // 20 frames a second of simulated time at speed 1, fps 20
  st::pacer p({1.0, 20.0, 4, 64});
  int sent = 0;
  for (int k = 0; k <= 10; ++k) sent += p.next(0.05 * k, false) == verdict::send;
  EXPECT_EQ(sent, 11);
}

TEST(StreamPacer, AtMaxSpeedTheFpsCapIsWaitedFor) {
  st::pacer p({std::nullopt, 50.0, 4, 64});
  const auto begin = std::chrono::steady_clock::now();
  for (int k = 0; k < 6; ++k) ASSERT_EQ(p.next(1.0 * k, false), verdict::send);
  EXPECT_GE(std::chrono::steady_clock::now() - begin, 99ms);  // 5 gaps of 20 ms
}

TEST(StreamPacer, RejectsAnEmptyWindow) {
  EXPECT_THROW(st::pacer({1.0, 30.0, 0, 64}), std::invalid_argument);
  EXPECT_THROW(st::pacer({1.0, 30.0, 4, 64, 0, 1000}), std::invalid_argument);
  EXPECT_THROW(st::pacer({1.0, 30.0, 4, 64, 1000, 0}), std::invalid_argument);
}

// Whether next() returns within 100 ms (it is left to finish on `pending`).
bool returns_soon(st::pacer& p, double t, std::future<verdict>& pending) {
  pending = std::async(std::launch::async, [&p, t] { return p.next(t, false); });
  return pending.wait_for(100ms) == std::future_status::ready;
}

// The verdict of a pending next() once it should have been released: a
// producer still held 2 s later is stopped (verdict::stopped), so that a
// failing test fails rather than hangs.
verdict released(st::pacer& p, std::future<verdict>& pending) {
  if (pending.wait_for(2s) != std::future_status::ready) p.stop();
  return pending.get();
}

TEST(StreamPacer, TheBytesOutstandingHoldTheProducerBeforeTheFrameWindowDoes) {
  // Frames of 300 bytes against 1000 bytes at a finite speed: a frame is
  // let through while fewer than 1000 bytes are outstanding, so four go (the
  // fourth at 900) and the fifth waits at 1200, although the frame window
  // (64) is far off, until the reader has taken one.
  st::pacer p({1000.0, std::nullopt, 4, 64, 100, 1000});
  std::future<verdict> pending;
  for (int k = 0; k < 4; ++k) {
    ASSERT_EQ(p.next(0.001 * k, false), verdict::send) << "frame " << k;
    p.handed(300);
  }
  EXPECT_FALSE(returns_soon(p, 0.004, pending)) << "1200 bytes outstanding: the producer waits";
  p.done(1, 300);  // 900 left
  EXPECT_EQ(released(p, pending), verdict::send);
}

TEST(StreamPacer, AtMaxSpeedTheSmallerByteWindowHolds) {
  st::pacer p({std::nullopt, std::nullopt, 4, 64, 500, 100000});
  ASSERT_EQ(p.next(0.0, false), verdict::send);
  p.handed(400);
  ASSERT_EQ(p.next(0.1, false), verdict::send);  // 400 < 500
  p.handed(400);
  std::future<verdict> pending;
  EXPECT_FALSE(returns_soon(p, 0.2, pending)) << "800 of 500 bytes: two frames are enough";
  p.done(2, 800);
  EXPECT_EQ(released(p, pending), verdict::send);
}

TEST(StreamPacer, AFrameLargerThanTheByteWindowStillStreamsOneAtATime) {
  st::pacer p({std::nullopt, std::nullopt, 4, 64, 1000, 1000});
  ASSERT_EQ(p.next(0.0, false), verdict::send);  // nothing outstanding: always one
  p.handed(1 << 20);
  std::future<verdict> pending;
  EXPECT_FALSE(returns_soon(p, 0.1, pending)) << "a second frame waits for the first";
  p.done(1, 1 << 20);
  EXPECT_EQ(released(p, pending), verdict::send);  // and the next huge one goes too
  p.handed(1 << 20);
  p.done(1, 1 << 20);
  EXPECT_EQ(p.next(0.2, false), verdict::send);
}

TEST(StreamPacer, SmallFramesAreHeldByTheFrameWindowAsBefore) {
  // 64 frames of 10 bytes are 640 bytes, far under the default byte
  // windows: the frame count is what holds the producer.
  st::pacer p({1000.0, std::nullopt, 4, 64});
  for (int k = 0; k < 64; ++k) {
    ASSERT_EQ(p.next(0.001 * k, false), verdict::send);
    p.handed(10);
  }
  std::future<verdict> pending;
  EXPECT_FALSE(returns_soon(p, 0.064, pending));
  p.done(1, 10);
  EXPECT_EQ(released(p, pending), verdict::send);
}

}  // namespace
