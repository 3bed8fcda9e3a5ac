#include <gtest/gtest.h>

#include <thread>

#include "ocelli/util/bounded_queue.h"
#include "ocelli/util/check.h"
#include "ocelli/util/ids.h"
#include "ocelli/util/log_limiter.h"
#include "ocelli/util/status.h"
#include "ocelli/util/string_util.h"

namespace ocelli {
namespace {

TEST(BoundedQueue, DropsOldestAndCounts) {
  BoundedQueue<int> q(3);
  for (int i = 0; i < 5; ++i) q.Push(i);
  EXPECT_EQ(q.drops(), 2u);
  EXPECT_EQ(*q.TryPop(), 2);  // 0 and 1 were dropped
  EXPECT_EQ(*q.TryPop(), 3);
  EXPECT_EQ(*q.TryPop(), 4);
  EXPECT_FALSE(q.TryPop().has_value());
}

TEST(BoundedQueue, PopWakesOnPushFromOtherThread) {
  BoundedQueue<int> q(2);
  std::thread t([&] { q.Push(7); });
  auto v = q.Pop(std::chrono::seconds(5));
  t.join();
  ASSERT_TRUE(v.has_value());
  EXPECT_EQ(*v, 7);
}

TEST(Ids, InvalidSentinelAndOrdering) {
  CameraId a;
  EXPECT_FALSE(a.valid());
  CameraId b(3), c(4);
  EXPECT_TRUE(b.valid());
  EXPECT_LT(b, c);
}

TEST(Check, ThrowsWithFileAndLine) {
  try {
    OCELLI_CHECK_EQ(1, 2);
    FAIL();
  } catch (const CheckError& e) {
    EXPECT_NE(std::string(e.what()).find("util_test.cc"), std::string::npos);
  }
}

TEST(Result, CarriesValueOrStatus) {
  Result<int> ok(5);
  EXPECT_TRUE(ok.ok());
  EXPECT_EQ(*ok, 5);
  Result<int> bad(Status::NotFound("x"));
  EXPECT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), StatusCode::kNotFound);
}

TEST(StringUtil, SplitKeepsEmptyFields) {
  auto f = Split("a,,b", ',');
  ASSERT_EQ(f.size(), 3u);
  EXPECT_EQ(f[1], "");
  EXPECT_EQ(Trim("  x \n"), "x");
}

// A peer retrying every 100 ms for 25 s: said at 0, 10 and 20 s, each with the count of
// the events it stands for (1, then 100 and 100), every event counted once.
TEST(LogLimiter, SaysTheFirstThenOncePerIntervalWithCounts) {
  LogLimiter limiter(10'000'000'000);
  std::vector<std::pair<int64_t, uint64_t>> said;
  for (int64_t t = 0; t <= 25'000'000'000; t += 100'000'000) {
    if (std::optional<uint64_t> n = limiter.Admit("node 1: refused", t)) said.push_back({t, *n});
  }
  ASSERT_EQ(said.size(), 3u);
  EXPECT_EQ(said[0], (std::pair<int64_t, uint64_t>{0, 1}));
  EXPECT_EQ(said[1], (std::pair<int64_t, uint64_t>{10'000'000'000, 100}));
  EXPECT_EQ(said[2], (std::pair<int64_t, uint64_t>{20'000'000'000, 100}));
  // Another kind is its own first.
  EXPECT_EQ(limiter.Admit("node 2: refused", 25'000'000'000), std::optional<uint64_t>(1));
}

}  // namespace
}  // namespace ocelli
