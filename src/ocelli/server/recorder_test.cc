// Recordings: rows handed over by the tracker's thread end up, all and in order, in
// NAME.csv (read back with the io layer's reader), NAME.trc and NAME.c3d.
#include "ocelli/server/recorder.h"

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <thread>

#include "ocelli/io/c3d.h"

namespace ocelli {
namespace {

std::vector<TrackRow> FrameRows(int64_t frame) {
  std::vector<TrackRow> rows;
  for (int id = 0; id < 3; ++id) {
    rows.push_back({frame, frame / 30.0, id,
                    Eigen::Vector3d(100 * id + 0.123456 * frame, -50.5 + frame, 1e-3 * frame), 4,
                    0.01 * id});
  }
  return rows;
}

TEST(Recorder, WritesEveryRowAsCsvTrcAndC3d) {
  const std::string dir = ::testing::TempDir() + "/recorder_test_" + std::to_string(::getpid());
  std::filesystem::remove_all(dir);
  Recorder rec({dir, 30, 10});
  rec.Append(FrameRows(0));  // not recording: dropped
  ASSERT_TRUE(rec.Start("take-1").ok());
  EXPECT_EQ(rec.Start("take-2").status().code(), StatusCode::kUnavailable);
  EXPECT_EQ(rec.File("take-1", "csv").status().code(), StatusCode::kUnavailable);
  std::vector<TrackRow> expected;
  for (int64_t f = 10; f < 310; ++f) {
    std::vector<TrackRow> rows = FrameRows(f);
    rec.Append(rows);
    expected.insert(expected.end(), rows.begin(), rows.end());
  }
  Result<nlohmann::json> stopped = rec.Stop();
  ASSERT_TRUE(stopped.ok()) << stopped.status().message();
  EXPECT_EQ((*stopped)["rows"], expected.size());
  EXPECT_EQ((*stopped)["formats"], nlohmann::json({"csv", "trc", "c3d"}));
  rec.Append(FrameRows(400));  // after the stop: not in the files
  Result<DownloadFile> csv = rec.File("take-1", "csv");
  ASSERT_TRUE(csv.ok()) << csv.status().message();
  Result<std::vector<TrackRow>> back = ReadTracksCsv(csv->path);
  ASSERT_TRUE(back.ok()) << back.status().message();
  ASSERT_EQ(back->size(), expected.size());
  for (size_t i = 0; i < expected.size(); ++i) {
    EXPECT_EQ((*back)[i].frame, expected[i].frame);
    EXPECT_EQ((*back)[i].id, expected[i].id);
    EXPECT_NEAR(((*back)[i].p_mm - expected[i].p_mm).norm(), 0, 1e-9);
  }
  Result<DownloadFile> c3d = rec.File("take-1", "c3d");
  ASSERT_TRUE(c3d.ok());
  Result<C3dContents> c = ReadC3d(c3d->path);
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_EQ(c->rows.size(), expected.size());
  EXPECT_NEAR(c->frame_rate_hz, 30, 1e-9);
  ASSERT_TRUE(rec.File("take-1", "trc").ok());
  EXPECT_GT(std::filesystem::file_size(rec.File("take-1", "trc")->path), 1000u);
  EXPECT_EQ(rec.File("take-1", "xls").status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(rec.File("nope", "csv").status().code(), StatusCode::kNotFound);
}

// While a recording is active its CSV and C3D are on disk (a crash of the main keeps
// them): read back before Stop, both hold every row handed over.
TEST(Recorder, ActiveRecordingIsOnDiskBeforeStop) {
  const std::string dir = ::testing::TempDir() + "/recorder_live_" + std::to_string(::getpid());
  std::filesystem::remove_all(dir);
  Recorder rec({dir, 30, 10});
  ASSERT_TRUE(rec.Start("live").ok());
  std::vector<TrackRow> expected;
  for (int64_t f = 0; f < 100; ++f) {
    std::vector<TrackRow> rows = FrameRows(f);
    rec.Append(rows);
    expected.insert(expected.end(), rows.begin(), rows.end());
  }
  // The writer thread's next pass puts them on disk; no deadline is asserted, the wait
  // only bounds a hung writer.
  // The CSV and the C3D are written one after the other in a pass: wait for both (a
  // reader between the two sees the C3D one pass behind).
  Result<std::vector<TrackRow>> csv = Status::NotFound("");
  Result<C3dContents> c = Status::NotFound("");
  for (int tries = 0; tries < 3000; ++tries) {
    csv = ReadTracksCsv(dir + "/live.csv");
    c = ReadC3d(dir + "/live.c3d");
    if (csv.ok() && csv->size() == expected.size() && c.ok() && c->rows.size() == expected.size())
      break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(csv.ok()) << csv.status().message();
  ASSERT_EQ(csv->size(), expected.size());
  EXPECT_TRUE(rec.active());
  ASSERT_TRUE(c.ok()) << c.status().message();
  ASSERT_EQ(c->rows.size(), expected.size());
  for (size_t i = 0; i < expected.size(); ++i) {
    EXPECT_EQ(c->rows[i].frame, expected[i].frame);
    EXPECT_EQ(c->labels.at(c->rows[i].id), "M" + std::to_string(expected[i].id));
    EXPECT_NEAR((c->rows[i].p_mm - expected[i].p_mm).norm(), 0, 1e-3);  // float32
  }
  ASSERT_TRUE(rec.Stop().ok());
}

TEST(Recorder, RefusesBadAndUsedNames) {
  const std::string dir = ::testing::TempDir() + "/recorder_names_" + std::to_string(::getpid());
  std::filesystem::remove_all(dir);
  Recorder rec({dir, 30, 10});
  for (const char* bad : {"up/../x", "a/b", "a b", ".hidden", "x;rm", ".."})
    EXPECT_EQ(rec.Start(bad).status().code(), StatusCode::kInvalidArgument) << bad;
  EXPECT_EQ(rec.Start(std::string(65, 'a')).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(rec.Stop().status().code(), StatusCode::kUnavailable);
  ASSERT_TRUE(rec.Start("ok_1").ok());
  ASSERT_TRUE(rec.Stop().ok());
  EXPECT_EQ(rec.Start("ok_1").status().code(), StatusCode::kInvalidArgument);  // used
  Result<nlohmann::json> auto_named = rec.Start("");
  ASSERT_TRUE(auto_named.ok());
  EXPECT_EQ((*auto_named)["name"].get<std::string>().rfind("rec-", 0), 0u);
}

}  // namespace
}  // namespace ocelli
