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

}  // namespace
