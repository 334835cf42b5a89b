// A deliberate data race: two threads increment one plain int. The tsan tree
// runs it and expects ThreadSanitizer's report, which shows that the tree's
// instrumentation and runtime catch a race (docs/testing.md).
#include <cstdio>
#include <thread>

namespace {
int counter = 0;

void increment_many() {
  for (int i = 0; i < 100000; ++i) ++counter;
}
}  // namespace

int main() {
  std::thread a(increment_many);
  std::thread b(increment_many);
  a.join();
  b.join();
  std::printf("counter = %d\n", counter);
  return 0;
}
