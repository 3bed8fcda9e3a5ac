// The commands on a full disk: a tmpfs of 64 KiB filled to the last byte (root only: the
// test mounts it; elsewhere it is skipped and says why). Each command must fail with exit
// 1 and a message naming its output, and leave nothing behind: no empty or partial file,
// no folder it made. Ground truth: the same commands on a normal folder succeed (so a
// failure here is the disk's).
#include <gtest/gtest.h>
#include <sys/mount.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "ocelli/io/csv_tables.h"
#include "ocelli/util/process.h"

namespace ocelli {
namespace {

namespace fs = std::filesystem;

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Every entry under `dir` but the filler.
std::vector<std::string> Left(const fs::path& dir) {
  std::vector<std::string> left;
  std::error_code ec;
  for (const auto& e : fs::recursive_directory_iterator(dir, ec))
    if (e.path().filename() != "fill") left.push_back(e.path().string());
  return left;
}

class FullDisk : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::temp_directory_path() / ("ocelli_full_" + std::to_string(::getpid())));
    fs::remove_all(*dir_);
    fs::create_directories(*dir_ / "full");
    // Board images for the calibrations, once.
    ASSERT_EQ(Run({"sim", "--scenario", "builtin:paper-board", "--frames", "12", "--out",
                   (*dir_ / "board").string()}),
              0)
        << ReadAll(*dir_ / "log.txt");
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }
  void SetUp() override {
    if (::geteuid() != 0) GTEST_SKIP() << "needs root to mount a tmpfs";
    const fs::path full = *dir_ / "full";
    if (::mount("tmpfs", full.c_str(), "tmpfs", 0, "size=64k") != 0)
      GTEST_SKIP() << "cannot mount a tmpfs: " << std::strerror(errno);
    mounted_ = true;
    // Filled to the last byte, as a full disk is.
    std::ofstream fill(full / "fill", std::ios::binary);
    const std::string block(4096, 'x');
    while (fill.write(block.data(), block.size())) {
    }
  }
  void TearDown() override {
    if (mounted_) ::umount((*dir_ / "full").c_str());
  }

  // The binary with `args`; stdout and stderr to log.txt (not on the full disk).
  static int Run(const std::vector<std::string>& args) {
    std::vector<std::string> argv = {OCELLI_EXE};
    argv.insert(argv.end(), args.begin(), args.end());
    fs::remove(*dir_ / "log.txt");
    Result<ChildProcess> c = ChildProcess::Spawn(argv, (*dir_ / "log.txt").string());
    if (!c.ok()) return -1;
    return c->Wait(300);
  }
  static fs::path Full(const std::string& name) { return *dir_ / "full" / name; }
  static fs::path Board() { return *dir_ / "board"; }

  // The command fails with exit 1, names `out` on stderr, and leaves nothing.
  void ExpectCleanFailure(const std::vector<std::string>& args, const std::string& out) {
    EXPECT_EQ(Run(args), 1) << ReadAll(*dir_ / "log.txt");
    const std::string log = ReadAll(*dir_ / "log.txt");
    EXPECT_NE(log.find(out), std::string::npos) << log;
    EXPECT_EQ(log.find("wrote"), std::string::npos) << log;
    EXPECT_EQ(Left(*dir_ / "full"), std::vector<std::string>{});
  }

  static fs::path* dir_;
  bool mounted_ = false;
};

fs::path* FullDisk::dir_ = nullptr;

TEST_F(FullDisk, CalibrateIntrinsics) {
  const std::vector<std::string> args = {
      "calibrate", "intrinsics", "--method", "zhang", "--images", (Board() / "cam0/*.png").string(),
      "--out"};
  auto with = [&](const fs::path& out) {
    std::vector<std::string> a = args;
    a.push_back(out.string());
    return a;
  };
  ASSERT_EQ(Run(with(*dir_ / "cam0.yaml")), 0) << ReadAll(*dir_ / "log.txt");
  ExpectCleanFailure(with(Full("cam0.yaml")), Full("cam0.yaml").string());
}

TEST_F(FullDisk, CalibrateRig) {
  ASSERT_EQ(Run({"calibrate", "rig", "--images", Board().string(), "--out",
                 (*dir_ / "rig.yaml").string()}),
            0)
      << ReadAll(*dir_ / "log.txt");
  ExpectCleanFailure(
      {"calibrate", "rig", "--images", Board().string(), "--out", Full("rig.yaml").string()},
      Full("rig.yaml").string());
}

TEST_F(FullDisk, ExperimentAccuracy) {
  ExpectCleanFailure({"experiment", "accuracy", "--out", Full("report").string()},
                     Full("report").string());
}

// At the start (the first write) and in the middle of the run (64 KiB holds the first
// frames of tracks.csv and tracks.c3d, not all 300).
TEST_F(FullDisk, TrackAtTheStartAndMidRun) {
  const std::vector<std::string> track = {
      "track", "--source", "sim:builtin:paper-circle-xy-3", "--formats", "csv,trc,c3d", "--out"};
  auto with = [&](const fs::path& out, const std::string& frames) {
    std::vector<std::string> a = track;
    a.push_back(out.string());
    a.push_back("--frames");
    a.push_back(frames);
    return a;
  };
  ASSERT_EQ(Run(with(*dir_ / "t", "300")), 0) << ReadAll(*dir_ / "log.txt");
  ASSERT_GT(fs::file_size(*dir_ / "t/tracks.csv") + fs::file_size(*dir_ / "t/tracks.c3d"),
            64u << 10);  // the outputs do not fit in the tmpfs
  ExpectCleanFailure(with(Full("t"), "300"), Full("t").string());
  fs::remove(Full("fill"));
  {
    std::ofstream fill(Full("fill"), std::ios::binary);
    fill << std::string(40 << 10, 'x');  // 24 KiB left: the first flushes fit
  }
  ExpectCleanFailure(with(Full("t"), "300"), Full("t").string());
}

// With rigid bodies, bodies.csv streams beside tracks.csv: a full disk at the start or
// in the middle of the run leaves neither (nor bodies_truth.csv).
TEST_F(FullDisk, TrackWithBodies) {
  auto with = [&](const fs::path& out) {
    return std::vector<std::string>{"track",     "--source", "sim:builtin:body-occluded-1",
                                    "--bodies",  "scenario", "--out",
                                    out.string()};
  };
  ASSERT_EQ(Run(with(*dir_ / "b")), 0) << ReadAll(*dir_ / "log.txt");
  ASSERT_TRUE(fs::exists(*dir_ / "b/bodies.csv"));
  ASSERT_TRUE(fs::exists(*dir_ / "b/bodies_truth.csv"));
  ASSERT_GT(fs::file_size(*dir_ / "b/tracks.csv") + fs::file_size(*dir_ / "b/bodies.csv"),
            64u << 10);  // the outputs do not fit in the tmpfs
  ExpectCleanFailure(with(Full("b")), Full("b").string());
  fs::remove(Full("fill"));
  {
    std::ofstream fill(Full("fill"), std::ios::binary);
    fill << std::string(40 << 10, 'x');  // 24 KiB left: the first flushes fit
  }
  ExpectCleanFailure(with(Full("b")), Full("b").string());
}

}  // namespace
}  // namespace ocelli
