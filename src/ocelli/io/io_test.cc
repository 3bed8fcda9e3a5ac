#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>

#include "ocelli/io/csv_tables.h"
#include "ocelli/io/frame_folder.h"
#include "ocelli/io/trc_writer.h"
#include "ocelli/io/yaml_reader.h"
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
    r.sd_mm = 0.05;
    r.filtered.p_mm = r.p_mm + Eigen::Vector3d(0.01, 0, 0);
    r.filtered.v_mm_per_s = Eigen::Vector3d(100, -2, 0.5);
    r.filtered.sd_mm = 0.04;
    r.filtered.v_sd_mm_per_s = 3;
    r.smoothed.p_mm = r.p_mm - Eigen::Vector3d(0, 0.01, 0);
    r.smoothed.v_mm_per_s = Eigen::Vector3d(99, -2, 0.5);
    r.smoothed.sd_mm = 0.03;
    r.smoothed.v_sd_mm_per_s = 2;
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
    EXPECT_EQ((*back)[i].sd_mm, 0.05);
    for (auto pick : {&TrackRow::filtered, &TrackRow::smoothed}) {
      EXPECT_NEAR(((*back)[i].*pick).p_mm.x() - (rows[i].*pick).p_mm.x(), 0.0, 1e-10);
      EXPECT_NEAR(((*back)[i].*pick).v_mm_per_s.x() - (rows[i].*pick).v_mm_per_s.x(), 0.0, 1e-10);
      EXPECT_EQ(((*back)[i].*pick).sd_mm, (rows[i].*pick).sd_mm);
      EXPECT_EQ(((*back)[i].*pick).v_sd_mm_per_s, (rows[i].*pick).v_sd_mm_per_s);
    }
  }
}

// Files of the older form (8 columns, no estimates) still read.
TEST(CsvTables, OlderTracksFormReads) {
  const std::string path = TempPath("tracks_v1.csv");
  {
    std::ofstream out(path);
    out << "frame,time_s,id,x_mm,y_mm,z_mm,n_cameras,residual_px\n0,0,3,1,2,3,4,0.1\n";
  }
  auto back = ReadTracksCsv(path);
  ASSERT_TRUE(back.ok()) << back.status().message();
  ASSERT_EQ(back->size(), 1u);
  EXPECT_EQ((*back)[0].id, 3);
  EXPECT_EQ((*back)[0].p_mm, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ((*back)[0].smoothed.sd_mm, 0);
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

#include "ocelli/io/c3d.h"

namespace ocelli {
namespace {

TEST(C3d, RoundTripThroughTheBinaryLayout) {
  std::vector<TrackRow> rows;
  for (int f = 0; f < 50; ++f) {
    rows.push_back({f, f / 100.0, 3, Eigen::Vector3d(10.25 + f, -20.5, 1000.125), 4, 0.3});
    if (f % 2 == 0) rows.push_back({f, f / 100.0, 8, Eigen::Vector3d(-5, 6.5, 7), 2, 1.2});
  }
  const std::string path = TempPath("t.c3d");
  ASSERT_TRUE(WriteC3d(path, rows, 100.0).ok());
  // The fixed parts of the layout, read byte by byte (C3D spec: header word 1 = 0x50 key,
  // word 2 = point count, words 7-8 = float scale -1, words 11-12 = rate).
  std::ifstream in(path, std::ios::binary);
  std::vector<unsigned char> b((std::istreambuf_iterator<char>(in)), {});
  ASSERT_GE(b.size(), 1536u);
  EXPECT_EQ(b[0], 2);
  EXPECT_EQ(b[1], 0x50);
  EXPECT_EQ(b[2] | (b[3] << 8), 2);   // two points
  EXPECT_EQ(b[8] | (b[9] << 8), 50);  // last frame
  EXPECT_EQ(b.size() % 512, 0u);
  EXPECT_EQ(b[512 + 3], 84);  // Intel
  auto c = ReadC3d(path);
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_DOUBLE_EQ(c->frame_rate_hz, 100.0);
  ASSERT_EQ(c->labels.size(), 2u);
  EXPECT_EQ(c->labels[0], "M3");
  EXPECT_EQ(c->labels[1], "M8");
  ASSERT_EQ(c->rows.size(), rows.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    EXPECT_NEAR((c->rows[i].p_mm - rows[i].p_mm).norm(), 0, 1e-3);  // float32
    EXPECT_EQ(c->rows[i].frame, rows[i].frame);
    EXPECT_EQ(c->rows[i].n_cameras, rows[i].n_cameras);
    EXPECT_NEAR(c->rows[i].residual_px, rows[i].residual_px, 0.051);
  }
}

TEST(C3d, RejectsGarbage) {
  const std::string path = TempPath("garbage.c3d");
  {
    std::ofstream out(path);
    out << "not a c3d file";
  }
  EXPECT_FALSE(ReadC3d(path).ok());
}

// The frame folder's index: frames by number from any image ending, cameras sorted by
// id, stray names and doubled frames reported by file, absurd frame numbers refused.
TEST(FrameFolder, IndexesFramesAndNamesWhatIsNotAFrame) {
  namespace fs = std::filesystem;
  const fs::path dir =
      fs::temp_directory_path() / ("ocelli_frame_folder_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "cam10");
  fs::create_directories(dir / "cam2");
  fs::create_directories(dir / "camera_notes");
  auto touch = [&](const fs::path& p) { std::ofstream(p) << "x"; };
  touch(dir / "cam2" / "000000.png");
  touch(dir / "cam2" / "000001.PNG");
  touch(dir / "cam10" / "000001.jpg");
  touch(dir / "cam10" / "000001.png");   // frame 1 twice
  touch(dir / "cam10" / "preview.png");  // not a frame number
  touch(dir / "cam10" / "readme.txt");   // not an image: ignored
  Result<FrameFolderIndex> index = IndexFrameFolder(dir.string());
  ASSERT_TRUE(index.ok()) << index.status().message();
  EXPECT_EQ(index->cameras, (std::vector<int64_t>{2, 10}));
  EXPECT_EQ(index->num_frames(), 2);
  EXPECT_EQ(index->Find(2, 1), (dir / "cam2" / "000001.PNG").string());
  EXPECT_EQ(index->Find(10, 0), "");
  EXPECT_EQ(index->Find(10, 1), (dir / "cam10" / "000001.jpg").string());
  ASSERT_EQ(index->problems.size(), 2u);
  const std::string all = index->problems[0] + "\n" + index->problems[1];
  EXPECT_NE(all.find("preview.png: file name is not a frame number"), std::string::npos) << all;
  EXPECT_NE(all.find("given twice"), std::string::npos) << all;
  EXPECT_EQ(FrameImagePath(dir.string(), 7, 42), (dir / "cam7" / "000042.png").string());

  touch(dir / "cam2" / "999999999.png");
  Result<FrameFolderIndex> huge = IndexFrameFolder(dir.string());
  ASSERT_FALSE(huge.ok());
  EXPECT_NE(huge.status().message().find("999999999.png"), std::string::npos);
  EXPECT_EQ(IndexFrameFolder((dir / "nothing").string()).status().code(), StatusCode::kNotFound);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace ocelli

#include "ocelli/io/track_files.h"

namespace ocelli {
namespace {

TrackRow Row(int64_t frame, int64_t id, double x) {
  return {frame, frame / 100.0, id, Eigen::Vector3d(x, -2.0 * x, 1000 + x), 3, 0.4};
}

// Rows of C3D contents back as (frame, label) -> x, for comparing with what was written.
std::map<std::pair<int64_t, std::string>, double> ByLabel(const C3dContents& c) {
  std::map<std::pair<int64_t, std::string>, double> m;
  for (const TrackRow& r : c.rows) m[{r.frame, c.labels.at(r.id)}] = r.p_mm.x();
  return m;
}
std::map<std::pair<int64_t, std::string>, double> ByLabel(const std::vector<TrackRow>& rows,
                                                          int64_t first_frame) {
  std::map<std::pair<int64_t, std::string>, double> m;
  for (const TrackRow& r : rows)
    m[{r.frame - first_frame, "M" + std::to_string(r.id)}] = r.p_mm.x();
  return m;
}

// The file is read while the writer still has it open, as a crash would leave it: after
// every Append it holds exactly the rows so far, through new markers beyond the reserved
// slots (the file laid out anew), a gap of frames and a late row written into its frame.
TEST(C3dStream, ReadsBackAfterEveryAppendAndFinishesExact) {
  const std::string path = TempPath("stream.c3d");
  Result<std::unique_ptr<C3dStreamWriter>> w = C3dStreamWriter::Create(path, 100.0);
  ASSERT_TRUE(w.ok()) << w.status().message();
  std::vector<TrackRow> all;
  auto append = [&](const std::vector<TrackRow>& rows) {
    all.insert(all.end(), rows.begin(), rows.end());
    ASSERT_TRUE((*w)->Append(rows, all).ok());
    Result<C3dContents> c = ReadC3d(path);
    ASSERT_TRUE(c.ok()) << c.status().message();
    EXPECT_EQ(ByLabel(*c), ByLabel(all, 5));
  };
  append({Row(5, 1, 1.5), Row(5, 2, 2.5)});
  append({Row(6, 1, 3.5), Row(8, 2, 4.5)});  // frame 7: nobody
  std::vector<TrackRow> many;
  for (int id = 10; id < 40; ++id) many.push_back(Row(9, id, id + 0.25));  // > 16 slots
  append(many);
  append({Row(7, 3, 7.75)});  // late: a frame already on disk
  append({Row(1000, 2, 9.0)});
  ASSERT_TRUE((*w)->Finish(all).ok());
  Result<C3dContents> c = ReadC3d(path);
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_EQ(c->labels.size(), 33u);  // exactly the markers seen: 1, 2, 10..39, 3
  EXPECT_EQ(c->labels.back(), "M3");
  EXPECT_EQ(ByLabel(*c), ByLabel(all, 5));
  EXPECT_EQ(std::filesystem::file_size(path) % 512, 0u);
}

// Past one byte of labels (255) and 16 bits of frames, the file still reads back whole.
TEST(C3d, MoreThan255MarkersAndMoreThan65535Frames) {
  std::vector<TrackRow> rows;
  for (int id = 0; id < 300; ++id) rows.push_back(Row(0, id, id));
  rows.push_back(Row(1, 299, -1));
  const std::string wide = TempPath("wide.c3d");
  ASSERT_TRUE(WriteC3d(wide, rows, 50.0).ok());
  Result<C3dContents> c = ReadC3d(wide);
  ASSERT_TRUE(c.ok()) << c.status().message();
  ASSERT_EQ(c->labels.size(), 300u);
  EXPECT_EQ(c->labels[256], "M256");
  EXPECT_EQ(ByLabel(*c), ByLabel(rows, 0));

  const std::vector<TrackRow> longer = {Row(0, 4, 1), Row(70000, 4, 2)};
  const std::string tall = TempPath("tall.c3d");
  ASSERT_TRUE(WriteC3d(tall, longer, 50.0).ok());
  c = ReadC3d(tall);
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_EQ(ByLabel(*c), ByLabel(longer, 0));
}

TEST(C3d, CutFileAndAbsurdFrameSpanAreNamedErrors) {
  std::vector<TrackRow> rows;
  for (int f = 0; f < 200; ++f) rows.push_back(Row(f, 1, f));
  const std::string path = TempPath("cut.c3d");
  ASSERT_TRUE(WriteC3d(path, rows, 50.0).ok());
  std::filesystem::resize_file(path, std::filesystem::file_size(path) - 1024);
  Result<C3dContents> c = ReadC3d(path);
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("truncated at frame"), std::string::npos)
      << c.status().message();
  // One row at frame 1e9 would be 1e9 empty frames.
  const Status s = WriteC3d(path, {Row(0, 1, 0), Row(1'000'000'000, 1, 0)}, 50.0);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("at most"), std::string::npos) << s.message();
}

// CSV and C3D on disk after each Flush, while the writer is open (what kill -9 leaves);
// TRC only after Close; Remove leaves nothing.
TEST(TrackFiles, FlushedRowsAreOnDiskBeforeClose) {
  namespace fs = std::filesystem;
  const fs::path dir = TempPath("track_files_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  TrackFilesOptions o;
  o.dir = dir.string();
  o.formats = {"csv", "trc", "c3d"};
  o.frame_rate_hz = 100;
  Result<std::unique_ptr<TrackFileWriter>> w = TrackFileWriter::Open(o);
  ASSERT_TRUE(w.ok()) << w.status().message();
  std::vector<TrackRow> all;
  for (int f = 0; f < 30; ++f) {
    std::vector<TrackRow> frame = {Row(f, 7, f + 0.5), Row(f, 9, -f - 0.5)};
    all.insert(all.end(), frame.begin(), frame.end());
    (*w)->Append(frame);
    if (f % 10 != 9) continue;
    ASSERT_TRUE((*w)->Flush().ok());
    Result<std::vector<TrackRow>> csv = ReadTracksCsv((dir / "tracks.csv").string());
    ASSERT_TRUE(csv.ok()) << csv.status().message();
    ASSERT_EQ(csv->size(), all.size());
    for (size_t i = 0; i < all.size(); ++i) EXPECT_NEAR((*csv)[i].p_mm.x(), all[i].p_mm.x(), 1e-10);
    Result<C3dContents> c3d = ReadC3d((dir / "tracks.c3d").string());
    ASSERT_TRUE(c3d.ok()) << c3d.status().message();
    EXPECT_EQ(ByLabel(*c3d), ByLabel(all, 0));
    EXPECT_EQ((*w)->flushed_last_frame(), f);
    EXPECT_FALSE(fs::exists(dir / "tracks.trc"));
  }
  ASSERT_TRUE((*w)->Close().ok());
  EXPECT_TRUE(fs::exists(dir / "tracks.trc"));
  (*w)->Remove();
  EXPECT_FALSE(fs::exists(dir / "tracks.csv"));
  EXPECT_FALSE(fs::exists(dir / "tracks.c3d"));
  EXPECT_FALSE(fs::exists(dir / "tracks.trc"));
  fs::remove_all(dir);
}

// YAML's complex keys (a list or a mapping as a key) are errors naming file and line in
// every reader built on YamlReader, never an exception (found by the fuzzers).
TEST(YamlReader, AListOrAMappingAsAKeyIsAnError) {
  for (const std::string& text :
       {std::string("a: 1\n? [x, y]\n: 2\n"), std::string("a: 1\n? {x: 1}\n: 2\n")}) {
    const YAML::Node y = YAML::Load(text);
    YamlReader known("k.yaml");
    EXPECT_FALSE(known.CheckKeys(y, "", {"a"}));
    EXPECT_NE(known.error().find("k.yaml:2: a key must be a name, not a "), std::string::npos)
        << known.error();
    YamlReader used("u.yaml");
    int a = 0;
    used.Get(y, "", "a", &a);
    used.CheckUnknown(y, "");
    EXPECT_NE(used.error().find("u.yaml:2: a key must be a name, not a "), std::string::npos)
        << used.error();
  }
}

}  // namespace
}  // namespace ocelli
