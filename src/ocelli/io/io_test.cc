#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "ocelli/io/csv_tables.h"
#include "ocelli/io/trc_writer.h"
#include "ocelli/util/string_util.h"

namespace ocelli {
namespace {

std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("ocelli_io_test_" + name)).string();
}

TEST(CsvTables, TracksRoundTripKeepsValuesTo1e10) {
  std::vector<TrackRow> rows;
  for (int f = 0; f < 5; ++f) {
    TrackRow r;
    r.frame = f;
    r.time_s = f / 30.0;
    r.id = 7;
    r.p_mm = Eigen::Vector3d(1.0 / 3.0 + f, -2.5e-3, 1234.56789012345);
    r.n_cameras = 4;
    r.residual_px = 0.0123;
    rows.push_back(r);
  }
  const std::string path = TempPath("tracks.csv");
  ASSERT_TRUE(WriteTracksCsv(path, rows).ok());
  auto back = ReadTracksCsv(path);
  ASSERT_TRUE(back.ok()) << back.status().message();
  ASSERT_EQ(back->size(), rows.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    EXPECT_NEAR(((*back)[i].p_mm - rows[i].p_mm).norm(), 0.0, 1e-10);
    EXPECT_EQ((*back)[i].id, 7);
    EXPECT_EQ((*back)[i].n_cameras, 4);
  }
}

TEST(CsvTables, BadFieldNamesFileAndLine) {
  const std::string path = TempPath("bad_truth.csv");
  {
    std::ofstream out(path);
    out << "frame,time_s,marker,x_mm,y_mm,z_mm\n0,0,1,1,2,3\n1,0.1,1,nan,2,3\n";
  }
  auto r = ReadTruthCsv(path);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find(path + ":3:"), std::string::npos) << r.status().message();
  EXPECT_NE(r.status().message().find("x_mm"), std::string::npos);
}

TEST(CsvTables, WrongHeaderIsRejected) {
  const std::string path = TempPath("bad_header.csv");
  {
    std::ofstream out(path);
    out << "frame,camera,u,v\n";
  }
  auto r = ReadDetectionsCsv(path);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find(":1: header"), std::string::npos);
}

TEST(Trc, WritesHeaderAndEmptyFieldsForMissingMarkers) {
  std::vector<TrackRow> rows(3);
  rows[0] = {0, 0.0, 1, Eigen::Vector3d(1, 2, 3), 4, 0.1};
  rows[1] = {0, 0.0, 2, Eigen::Vector3d(4, 5, 6), 4, 0.1};
  rows[2] = {1, 0.1, 1, Eigen::Vector3d(7, 8, 9), 4, 0.1};
  const std::string path = TempPath("t.trc");
  ASSERT_TRUE(WriteTrc(path, rows, 10.0).ok());
  std::string text;
  ASSERT_TRUE(ReadTextFile(path, &text));
  std::vector<std::string> lines = Split(text, '\n');
  ASSERT_GE(lines.size(), 8u);
  EXPECT_EQ(Split(lines[2], '\t')[2], "2");  // NumFrames
  EXPECT_EQ(Split(lines[2], '\t')[3], "2");  // NumMarkers
  // Frame 2: marker 2 missing -> three empty fields at the end.
  std::vector<std::string> f = Split(lines[7], '\t');
  ASSERT_EQ(f.size(), 8u);
  EXPECT_EQ(f[0], "2");
  EXPECT_EQ(f[2], "7.0");
  EXPECT_EQ(f[5], "");
}

}  // namespace
}  // namespace ocelli
