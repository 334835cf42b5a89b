// The clock of a stream: pacing, pause, stop, interrupt, the fps cap and the
// window of outstanding frames, on a clock the test moves by hand: due
// times are asserted exactly, and a held producer is seen waiting, never
// inferred from a sleep.
#include "formation/api/stream_pacer.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <future>
#include <memory>
#include <vector>

#include "api/manual_pacer_clock.hpp"

namespace {

namespace st = formation::api::stream;
using formation::test::manual_pacer_clock;
using verdict = st::pacer::verdict;
using namespace std::chrono_literals;

st::pacer::settings max_speed(long window = 4) { return {std::nullopt, std::nullopt, window, 64}; }

struct paced {
  std::shared_ptr<manual_pacer_clock> clock = std::make_shared<manual_pacer_clock>();
  manual_pacer_clock::time_point start = clock->now();
  st::pacer p;
  explicit paced(st::pacer::settings s) : p(s, clock) {}

  // next(t) on a thread of its own.
  std::future<verdict> next_async(double t, bool last = false) {
    return std::async(std::launch::async, [this, t, last] { return p.next(t, last); });
  }
  // The producer is held (a wait without a deadline) and has not returned.
  [[nodiscard]] bool held(std::future<verdict>& pending, long since = 0) const {
    return clock->waits_with(std::nullopt, since) &&
           pending.wait_for(0s) == std::future_status::timeout;
  }
};

// The verdict of a pending next() once released: a producer still held 2 s
// later is stopped (verdict::stopped), so that a failing test fails rather
// than hangs.
verdict released(st::pacer& p, std::future<verdict>& pending) {
  if (pending.wait_for(2s) != std::future_status::ready) p.stop();
  return pending.get();
}

TEST(StreamPacer, AtMaxSpeedTheWindowOfOutstandingFramesHoldsTheProducer) {
  paced s(max_speed(2));
  EXPECT_EQ(s.p.next(0.0, false), verdict::send);
  s.p.handed();
  EXPECT_EQ(s.p.next(0.1, false), verdict::send);
  s.p.handed();
  auto third = s.next_async(0.2);
  EXPECT_TRUE(s.held(third)) << "two frames outstanding: the producer must wait";
  s.p.done();  // the reader took one
  EXPECT_EQ(released(s.p, third), verdict::send);
}

TEST(StreamPacer, PauseHoldsTheProducerUntilResume) {
  paced s(max_speed());
  ASSERT_EQ(s.p.next(0.0, false), verdict::send);
  s.p.pause();
  EXPECT_TRUE(s.p.paused());
  auto next = s.next_async(0.1);
  EXPECT_TRUE(s.held(next));
  s.p.resume();
  EXPECT_EQ(released(s.p, next), verdict::send);
  EXPECT_EQ(s.p.last_time(), 0.1);
}

TEST(StreamPacer, StopWakesAPausedProducer) {
  paced s(max_speed());
  ASSERT_EQ(s.p.next(0.0, false), verdict::send);
  s.p.pause();
  auto next = s.next_async(0.1);
  ASSERT_TRUE(s.held(next));
  s.p.stop();
  EXPECT_EQ(next.get(), verdict::stopped);
  EXPECT_TRUE(s.p.stopped());
  EXPECT_EQ(s.p.next(0.2, false), verdict::stopped);  // and stays stopped
}

TEST(StreamPacer, InterruptEndsOneWaitOnly) {
  paced s(max_speed());
  s.p.interrupt();
  EXPECT_EQ(s.p.next(0.0, false), verdict::interrupted);
  EXPECT_EQ(s.p.next(0.0, false), verdict::send);
}

// At speed 2, sample t is due 1/2·t wall seconds after the first: each
// sample waits for exactly that time (0.125 s steps: exact in binary).
TEST(StreamPacer, AFiniteSpeedPacesSimulatedTimeOnTheWallClock) {
  paced s({2.0, std::nullopt, 4, 64});
  auto producer = std::async(std::launch::async, [&] {
    std::vector<verdict> out;
    for (int k = 0; k <= 8; ++k) out.push_back(s.p.next(0.125 * k, false));
    return out;
  });
  for (int k = 1; k <= 8; ++k) {
    const auto due = s.start + std::chrono::microseconds(62'500) * k;
    ASSERT_TRUE(s.clock->waits_with(due)) << "sample " << k << " does not wait for its due time";
    s.clock->set(due);
  }
  EXPECT_EQ(producer.get(), std::vector<verdict>(9, verdict::send));
}

// Paused for 5 wall seconds, the clock re-anchors: the next sample is due
// its own interval after the resume, not at once.
TEST(StreamPacer, ResumeReanchorsTheClockWhereTheStreamIs) {
  paced s({1.0, std::nullopt, 4, 64});
  ASSERT_EQ(s.p.next(0.0, false), verdict::send);
  s.p.pause();
  s.clock->set(s.start + 5s);
  s.p.resume();
  auto next = s.next_async(0.25);
  EXPECT_TRUE(s.clock->waits_with(s.start + 5s + 250ms));
  s.clock->set(s.start + 5s + 250ms);
  EXPECT_EQ(released(s.p, next), verdict::send);
}

TEST(StreamPacer, TheFpsCapSkipsSamplesAtAFiniteSpeedButNeverTheLast) {
  // 1000 samples due within 10 ms, at most one frame a second: the first
  // and the last go, everything between is skipped without waiting
  paced s({100.0, 1.0, 4, 64});
  int sent = 0;
  int skipped = 0;
  for (int k = 0; k < 999; ++k) {
    const verdict v = s.p.next(0.001 * k, false);
    sent += v == verdict::send;
    skipped += v == verdict::skip;
  }
  EXPECT_EQ(s.clock->waits(), 0) << "a skipped sample does not wait";
  s.clock->set(s.start + 10ms);
  EXPECT_EQ(s.p.next(0.999, true), verdict::send);
  EXPECT_EQ(sent, 1);
  EXPECT_EQ(skipped, 998);
}

TEST(StreamPacer, SamplesExactlyOneFrameApartAreAllSent) {
  // 20 frames a second of simulated time at speed 1, fps 20: 0.05 is not
  // exact in binary, and no sample may be lost to its rounding
  paced s({1.0, 20.0, 4, 64});
  auto producer = std::async(std::launch::async, [&] {
    int sent = 0;
    for (int k = 0; k <= 10; ++k) sent += s.p.next(0.05 * k, false) == verdict::send;
    return sent;
  });
  for (int k = 1; k <= 10; ++k) {
    ASSERT_TRUE(s.clock->advance_to_next_deadline(s.clock->waits())) << "sample " << k;
  }
  EXPECT_EQ(producer.get(), 11);
}

TEST(StreamPacer, AtMaxSpeedTheFpsCapIsWaitedFor) {
  paced s({std::nullopt, 50.0, 4, 64});
  auto producer = std::async(std::launch::async, [&] {
    for (int k = 0; k < 6; ++k) {
      if (s.p.next(1.0 * k, false) != verdict::send) return false;
    }
    return true;
  });
  for (int k = 1; k < 6; ++k) {
    const auto due = s.start + 20ms * k;  // one frame per 1/50 s
    ASSERT_TRUE(s.clock->waits_with(due)) << "frame " << k;
    s.clock->set(due);
  }
  EXPECT_TRUE(producer.get());
}

TEST(StreamPacer, RejectsAnEmptyWindowOrNoClock) {
  EXPECT_THROW(st::pacer({1.0, 30.0, 0, 64}), std::invalid_argument);
  EXPECT_THROW(st::pacer({1.0, 30.0, 4, 64, 0, 1000}), std::invalid_argument);
  EXPECT_THROW(st::pacer({1.0, 30.0, 4, 64, 1000, 0}), std::invalid_argument);
  EXPECT_THROW(st::pacer({1.0, 30.0, 4, 64}, nullptr), std::invalid_argument);
}

TEST(StreamPacer, TheBytesOutstandingHoldTheProducerBeforeTheFrameWindowDoes) {
  // Frames of 300 bytes against 1000 bytes at a finite speed: a frame is
  // let through while fewer than 1000 bytes are outstanding, so four go (the
  // fourth at 900) and the fifth waits at 1200, although the frame window
  // (64) is far off, until the reader has taken one.
  paced s({1000.0, std::nullopt, 4, 64, 100, 1000});
  ASSERT_EQ(s.p.next(0.0, false), verdict::send);
  s.p.handed(300);
  s.clock->set(s.start + 1s);  // every later sample is overdue
  for (int k = 1; k < 4; ++k) {
    ASSERT_EQ(s.p.next(0.001 * k, false), verdict::send) << "frame " << k;
    s.p.handed(300);
  }
  auto pending = s.next_async(0.004);
  EXPECT_TRUE(s.held(pending)) << "1200 bytes outstanding: the producer waits";
  s.p.done(1, 300);  // 900 left
  EXPECT_EQ(released(s.p, pending), verdict::send);
}

TEST(StreamPacer, AtMaxSpeedTheSmallerByteWindowHolds) {
  paced s({std::nullopt, std::nullopt, 4, 64, 500, 100000});
  ASSERT_EQ(s.p.next(0.0, false), verdict::send);
  s.p.handed(400);
  ASSERT_EQ(s.p.next(0.1, false), verdict::send);  // 400 < 500
  s.p.handed(400);
  auto pending = s.next_async(0.2);
  EXPECT_TRUE(s.held(pending)) << "800 of 500 bytes: two frames are enough";
  s.p.done(2, 800);
  EXPECT_EQ(released(s.p, pending), verdict::send);
}

TEST(StreamPacer, AFrameLargerThanTheByteWindowStillStreamsOneAtATime) {
  paced s({std::nullopt, std::nullopt, 4, 64, 1000, 1000});
  ASSERT_EQ(s.p.next(0.0, false), verdict::send);  // nothing outstanding: always one
  s.p.handed(1 << 20);
  auto pending = s.next_async(0.1);
  EXPECT_TRUE(s.held(pending)) << "a second frame waits for the first";
  s.p.done(1, 1 << 20);
  EXPECT_EQ(released(s.p, pending), verdict::send);  // and the next huge one goes too
  s.p.handed(1 << 20);
  s.p.done(1, 1 << 20);
  EXPECT_EQ(s.p.next(0.2, false), verdict::send);
}

TEST(StreamPacer, SmallFramesAreHeldByTheFrameWindowAsBefore) {
  // 64 frames of 10 bytes are 640 bytes, far under the default byte
  // windows: the frame count is what holds the producer.
  paced s({1000.0, std::nullopt, 4, 64});
  ASSERT_EQ(s.p.next(0.0, false), verdict::send);
  s.p.handed(10);
  s.clock->set(s.start + 1s);
  for (int k = 1; k < 64; ++k) {
    ASSERT_EQ(s.p.next(0.001 * k, false), verdict::send);
    s.p.handed(10);
  }
  auto pending = s.next_async(0.064);
  EXPECT_TRUE(s.held(pending));
  s.p.done(1, 10);
  EXPECT_EQ(released(s.p, pending), verdict::send);
}

}  // namespace
