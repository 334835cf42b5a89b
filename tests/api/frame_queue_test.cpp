// Backpressure of a stream: bounded, newest kept, drops counted once.
#include "formation/api/frame_queue.hpp"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

namespace {

using frame_queue = formation::api::frame_queue<std::string>;

TEST(FrameQueue, KeepsOrderWithinCapacity) {
  frame_queue q(3);
  q.push("a");
  q.push("b");
  ASSERT_EQ(q.size(), 2u);
  EXPECT_EQ(q.take()->frame, "a");
  EXPECT_EQ(q.take()->frame, "b");
  EXPECT_FALSE(q.take().has_value());
}

TEST(FrameQueue, AFullQueueDropsTheOldestAndTheNextTakeSaysHowMany) {
  frame_queue q(2);
  EXPECT_FALSE(q.push("1"));
  EXPECT_FALSE(q.push("2"));
  for (const char* f : {"3", "4", "5"}) EXPECT_TRUE(q.push(f)) << "full: " << f << " drops one";
  EXPECT_EQ(q.size(), 2u);  // bounded whatever the producer does
  const auto first = q.take();
  EXPECT_EQ(first->frame, "4");
  EXPECT_EQ(first->dropped_before, 3);
  const auto second = q.take();
  EXPECT_EQ(second->frame, "5");
  EXPECT_EQ(second->dropped_before, 0);  // counted once
  EXPECT_EQ(q.dropped_total(), 3);
}

TEST(FrameQueue, ASlowReaderOfCapacityOneAlwaysGetsTheNewest) {
  frame_queue q(1);
  for (int i = 0; i < 1000; ++i) q.push(std::to_string(i));
  const auto t = q.take();
  EXPECT_EQ(t->frame, "999");
  EXPECT_EQ(t->dropped_before, 999);
  EXPECT_THROW(frame_queue(0), std::invalid_argument);
}

TEST(FrameQueue, AFrameJoinsOnlyWhileTheWaitingOnesHoldFewerBytesThanTheBound) {
  frame_queue q(100, 1000);
  EXPECT_FALSE(q.push("a", 400));
  EXPECT_FALSE(q.push("b", 400));
  EXPECT_FALSE(q.push("c", 400));  // 800 < 1000 waited: it joins (1200)
  EXPECT_EQ(q.bytes(), 1200u);
  const auto dropped = q.push("d", 400);  // 1200 ≥ 1000: the oldest go until below
  EXPECT_EQ(dropped.frames, 1);
  EXPECT_EQ(dropped.bytes, 400u);
  EXPECT_EQ(q.size(), 3u);
  EXPECT_EQ(q.bytes(), 1200u);
  const auto t = q.take();
  EXPECT_EQ(t->frame, "b");
  EXPECT_EQ(t->bytes, 400u);
  EXPECT_EQ(t->dropped_before, 1);
  EXPECT_EQ(q.bytes(), 800u);
}

TEST(FrameQueue, AFrameOverTheByteBoundIsKeptAlone) {
  frame_queue q(8, 1000);
  q.push("small", 10);
  q.push("small", 10);
  EXPECT_FALSE(q.push("huge", 1 << 20)) << "20 bytes waited: the huge frame joins";
  const auto next = q.push("newest", 10);
  EXPECT_EQ(next.frames, 3);  // the huge frame and the two before it
  EXPECT_EQ(next.bytes, (1u << 20) + 20u);
  EXPECT_EQ(q.size(), 1u);
  EXPECT_EQ(q.take()->frame, "newest");
  EXPECT_EQ(q.bytes(), 0u);
  EXPECT_FALSE(q.push("huge", 1 << 20)) << "an empty queue takes any frame";
  EXPECT_EQ(q.take()->bytes, 1u << 20);
}

TEST(FrameQueue, FramesUnderTheByteBoundAreCountedAsBefore) {
  frame_queue q(2, 1 << 20);
  q.push("1", 100);
  q.push("2", 100);
  const auto d = q.push("3", 100);
  EXPECT_EQ(d.frames, 1);  // the frame capacity, not the bytes
  EXPECT_EQ(q.bytes(), 200u);
  EXPECT_THROW(frame_queue(1, 0), std::invalid_argument);
}

}  // namespace
