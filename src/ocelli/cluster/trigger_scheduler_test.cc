// TriggerScheduler on a fake clock: it waits for the configured cameras, never has more
// than max_in_flight frame sets out, keeps the rate without bursting after a stall,
// stops after num_frames, in free-running mode sends one START, and pauses and resumes
// without losing or repeating a sequence number.
#include "ocelli/cluster/trigger_scheduler.h"

#include <gtest/gtest.h>

namespace ocelli {
namespace {

constexpr int64_t kT0 = 5'000'000'000;  // fake monotonic start
const std::vector<CameraId> kCams01 = {CameraId(0), CameraId(1)};

TEST(TriggerScheduler, WaitsForTheConfiguredCamerasBeforeTheFirstTriggerOnly) {
  TriggerSchedulerOptions o;
  o.rate_hz = 0;
  o.wait_for_cameras = {CameraId(0), CameraId(1)};
  TriggerScheduler s(o);
  EXPECT_FALSE(s.NextTrigger(kT0, {}, 0));
  EXPECT_FALSE(s.NextTrigger(kT0, {CameraId(0)}, 0));
  EXPECT_FALSE(s.started());
  const auto t = s.NextTrigger(kT0, kCams01, 0);
  ASSERT_TRUE(t);
  EXPECT_EQ(t->sequence, 0);
  EXPECT_EQ(t->cameras, kCams01);
  // Afterwards a camera dropping out does not stop the trigger (the deadline covers it),
  // but no camera at all does.
  const auto t1 = s.NextTrigger(kT0, {CameraId(1)}, 0);
  ASSERT_TRUE(t1);
  EXPECT_EQ(t1->sequence, 1);
  EXPECT_EQ(t1->primary, CameraId(1));  // the primary (0) is gone: the lowest online
  EXPECT_FALSE(s.NextTrigger(kT0, {}, 0));
}

TEST(TriggerScheduler, NeverMoreThanMaxInFlight) {
  TriggerSchedulerOptions o;
  o.rate_hz = 0;  // as fast as the in-flight bound allows
  o.max_in_flight = 3;
  TriggerScheduler s(o);
  int in_flight = 0;
  for (int i = 0; i < 10; ++i) {
    if (s.NextTrigger(kT0, kCams01, in_flight)) ++in_flight;
  }
  EXPECT_EQ(in_flight, o.max_in_flight);
  EXPECT_EQ(s.next_sequence(), 3);
  --in_flight;  // one frame set came out
  ASSERT_TRUE(s.NextTrigger(kT0, kCams01, in_flight));
  EXPECT_FALSE(s.NextTrigger(kT0, kCams01, in_flight + 1));
  EXPECT_EQ(s.next_sequence(), 4);
}

TEST(TriggerScheduler, KeepsTheRateAndDoesNotBurstAfterAStall) {
  TriggerSchedulerOptions o;
  o.rate_hz = 100;
  o.max_in_flight = 1000;
  o.start_time_s = 2.0;
  o.frame_period_s = 0.01;
  TriggerScheduler s(o);
  const int64_t period = s.period_ns();
  ASSERT_EQ(period, 10'000'000);
  // The schedule starts from 0, so the first trigger is like one after a stall: at most
  // one more at once, then one per period.
  int first = 0;
  while (s.NextTrigger(kT0, kCams01, 0)) ++first;
  EXPECT_GE(first, 1);
  EXPECT_LE(first, 2);
  EXPECT_FALSE(s.NextTrigger(kT0 + period - 1, kCams01, 0));
  EXPECT_EQ(s.NextDueNs(kCams01, 0), kT0 + period);
  const auto t1 = s.NextTrigger(kT0 + period, kCams01, 0);
  ASSERT_TRUE(t1);
  EXPECT_EQ(t1->sequence, first);
  // Scene time from the sequence number, not from the clock.
  EXPECT_DOUBLE_EQ(t1->time_s, o.start_time_s + first * o.frame_period_s);
  // A stall of 10 periods: not 10 triggers to catch up, at most one extra, then the
  // period again from the stall's end.
  const int64_t late = kT0 + 11 * period;
  int at_once = 0;
  while (s.NextTrigger(late, kCams01, 0)) ++at_once;
  EXPECT_GE(at_once, 1);
  EXPECT_LE(at_once, 2);
  EXPECT_FALSE(s.NextTrigger(late + period - 1, kCams01, 0));
  EXPECT_TRUE(s.NextTrigger(late + period, kCams01, 0));
}

TEST(TriggerScheduler, StopsAfterNumFrames) {
  TriggerSchedulerOptions o;
  o.rate_hz = 0;
  o.num_frames = 5;
  TriggerScheduler s(o);
  int n = 0;
  for (int i = 0; i < 20; ++i) n += s.NextTrigger(kT0 + i, kCams01, 0) ? 1 : 0;
  EXPECT_EQ(n, 5);
}

TEST(TriggerScheduler, FreeRunningSendsOneStartOnceTheCamerasAreThere) {
  TriggerSchedulerOptions o;
  o.mode = TriggerMode::kFreeRunning;
  o.rate_hz = 30;
  o.wait_for_cameras = {CameraId(0), CameraId(1)};
  TriggerScheduler s(o);
  const int64_t wall = 1'700'000'000'000'000'000;
  EXPECT_FALSE(s.NextDueNs(kCams01, 0));
  EXPECT_FALSE(s.FreeRunningStart(wall, {CameraId(0)}));
  EXPECT_FALSE(s.StartForLateNode());
  const auto start = s.FreeRunningStart(wall, kCams01);
  ASSERT_TRUE(start);
  EXPECT_EQ(start->command, ControlMsg::Command::kStart);
  EXPECT_EQ(start->start_wall_ns, wall + kFreeRunningStartLeadNs);
  EXPECT_EQ(start->period_ns, 33'333'333);              // 1 s / 30, rounded to the nearest ns
  EXPECT_FALSE(s.FreeRunningStart(wall + 1, kCams01));  // once
  EXPECT_FALSE(s.NextTrigger(kT0, kCams01, 0));         // the nodes time their frames
  const auto late = s.StartForLateNode();
  ASSERT_TRUE(late);
  EXPECT_EQ(late->start_wall_ns, start->start_wall_ns);
  EXPECT_EQ(late->period_ns, start->period_ns);
}

TEST(TriggerScheduler, PauseStopsTriggersAndResumeGoesOnWithTheNextSequence) {
  TriggerSchedulerOptions o;
  o.rate_hz = 100;  // a trigger every 10 ms
  TriggerScheduler s(o);
  const int64_t ms = 1'000'000;
  ASSERT_TRUE(s.NextTrigger(kT0, kCams01, 0));
  ASSERT_TRUE(s.NextTrigger(kT0 + 10 * ms, kCams01, 0));
  EXPECT_FALSE(s.SetPaused(true, kT0 + 12 * ms));  // sequence mode: no message to send
  EXPECT_TRUE(s.paused());
  EXPECT_FALSE(s.NextDueNs(kCams01, 0));
  for (int64_t t = 12; t < 500; t += 5) EXPECT_FALSE(s.NextTrigger(kT0 + t * ms, kCams01, 0));
  EXPECT_FALSE(s.SetPaused(true, kT0 + 500 * ms));  // no change
  s.SetPaused(false, kT0 + 500 * ms);
  // Due at once, not in a burst for the paused half second, and numbered on.
  const auto t = s.NextTrigger(kT0 + 500 * ms, kCams01, 0);
  ASSERT_TRUE(t);
  EXPECT_EQ(t->sequence, 2);
  EXPECT_DOUBLE_EQ(t->time_s, 2 * o.frame_period_s);
  EXPECT_FALSE(s.NextTrigger(kT0 + 501 * ms, kCams01, 0));
  EXPECT_TRUE(s.NextTrigger(kT0 + 510 * ms, kCams01, 0));
}

TEST(TriggerScheduler, FreeRunningPauseSendsStopAndResumeTheSameStart) {
  TriggerSchedulerOptions o;
  o.mode = TriggerMode::kFreeRunning;
  o.rate_hz = 50;
  TriggerScheduler s(o);
  const int64_t wall = 1'700'000'000'000'000'000;
  EXPECT_FALSE(s.SetPaused(true, kT0));             // before free running began: nothing to stop
  EXPECT_FALSE(s.FreeRunningStart(wall, kCams01));  // paused: no start either
  EXPECT_FALSE(s.SetPaused(false, kT0).has_value());
  const auto start = s.FreeRunningStart(wall, kCams01);
  ASSERT_TRUE(start);
  const auto stop = s.SetPaused(true, kT0 + 1);
  ASSERT_TRUE(stop);
  EXPECT_EQ(stop->command, ControlMsg::Command::kStop);
  EXPECT_FALSE(s.StartForLateNode());  // a node joining during the pause waits too
  const auto resume = s.SetPaused(false, kT0 + 2);
  ASSERT_TRUE(resume);
  EXPECT_EQ(resume->command, ControlMsg::Command::kStart);
  // The same time base: frame indices keep counting the wall clock, none repeats.
  EXPECT_EQ(resume->start_wall_ns, start->start_wall_ns);
  EXPECT_EQ(resume->period_ns, start->period_ns);
}

// The main's I/O thread sleeps until NextDueNs: while only an event can make a trigger
// due it must be none, not a time in the past (that was a busy loop at full rate).
TEST(TriggerScheduler, NextDueIsNoneWhileOnlyAnEventCanMakeATriggerDue) {
  TriggerSchedulerOptions o;
  o.rate_hz = 0;
  o.max_in_flight = 2;
  o.num_frames = 3;
  o.wait_for_cameras = {CameraId(0), CameraId(1)};
  TriggerScheduler s(o);
  EXPECT_FALSE(s.NextDueNs({CameraId(0)}, 0));  // camera 1 not there yet
  EXPECT_FALSE(s.NextDueNs({}, 0));
  ASSERT_TRUE(s.NextDueNs(kCams01, 0));
  EXPECT_LE(*s.NextDueNs(kCams01, 0), kT0);  // due now
  ASSERT_TRUE(s.NextTrigger(kT0, kCams01, 0));
  ASSERT_TRUE(s.NextTrigger(kT0, kCams01, 1));
  EXPECT_FALSE(s.NextTrigger(kT0, kCams01, 2));
  EXPECT_FALSE(s.NextDueNs(kCams01, 2));  // the bound: a frame set leaving wakes the main
  ASSERT_TRUE(s.NextDueNs(kCams01, 1));
  ASSERT_TRUE(s.NextTrigger(kT0 + 1, kCams01, 1));
  EXPECT_FALSE(s.NextDueNs(kCams01, 0));  // all 3 triggered
  // Started once: a camera of wait_for_cameras dropping out does not hold it back.
  TriggerScheduler t(o);
  ASSERT_TRUE(t.NextTrigger(kT0, kCams01, 0));
  EXPECT_TRUE(t.NextDueNs({CameraId(1)}, 0));
}

}  // namespace
}  // namespace ocelli
