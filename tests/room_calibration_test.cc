// From images to a calibrated, world-aligned rig with the command, as docs/calibration.md
// tells it (each step's numbers, against the simulator's truth):
//   - the papers' board: `calibrate rig`, then `calibrate world` with the board of frame 0
//     on the floor; `experiment accuracy` with 4 cameras: mean error <= 0.1 mm;
//   - the room: room-wand-8 rendered at 2 frames/s (121 wand poses over its 60 s),
//     `calibrate wand` (with its coverage picture), `calibrate world` on 3 frames of room-lframe-8,
//     then `rig compare` with the simulator's rig (centres within 1 mm, orientations within 0.02
//     deg) and `track` of 20 frames of room-markers-8 with the calibrated rig (RMSE <= 0.2 mm).
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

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

class RoomCalibration : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("ocelli_room_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string P(const std::string& name) const { return (dir_ / name).string(); }

  // Exit code; the output (stdout and stderr) in log_.
  int Run(const std::vector<std::string>& args, int timeout_s = 120) {
    std::vector<std::string> argv = {OCELLI_EXE};
    argv.insert(argv.end(), args.begin(), args.end());
    const std::string log = P("log.txt");
    fs::remove(log);
    Result<ChildProcess> c = ChildProcess::Spawn(argv, log);
    if (!c.ok()) return -1;
    const int rc = c->Wait(timeout_s);
    log_ = ReadAll(log);
    return rc;
  }
  // The last line of the log that is a JSON object (with --json, stdout's object).
  nlohmann::json Json() const {
    std::istringstream in(log_);
    std::string line, last;
    while (std::getline(in, line)) {
      if (!line.empty() && line[0] == '{') last = line;
    }
    return nlohmann::json::parse(last, nullptr, false);
  }

  fs::path dir_;
  std::string log_;
};

TEST_F(RoomCalibration, PaperBoardAlignedByTheWorldStepMeasuresTheBoardToATenthOfAMillimetre) {
  ASSERT_EQ(Run({"sim", "--scenario", "builtin:paper-board", "--out", P("board")}), 0) << log_;
  ASSERT_EQ(Run({"calibrate", "rig", "--images", P("board"), "--out", P("rig.yaml")}), 0) << log_;
  ASSERT_EQ(Run({"calibrate", "world", "--rig", P("rig.yaml"), "--board-images", P("board"),
                 "--board-frame", "0", "--out", P("world.yaml"), "--json"}),
            0)
      << log_;
  const nlohmann::json w = Json();
  ASSERT_TRUE(w.is_object()) << log_;
  EXPECT_LT(w["fit_rms_mm"].get<double>(), 0.05) << log_;
  ASSERT_EQ(Run({"experiment", "accuracy", "--rig", P("world.yaml"), "--out", P("acc"), "--json"}),
            0)
      << log_;
  const nlohmann::json a = Json();
  ASSERT_TRUE(a.is_object()) << log_;
  EXPECT_NE(a["calibration"].get<std::string>().find("floor board"), std::string::npos);
  bool found = false;
  for (const auto& row : a["rows"]) {
    if (row["cameras"].size() != 4) continue;
    found = true;
    std::printf("4 cameras: mean %.4f mm, max %.4f mm\n", row["lm_mean_mm"].get<double>(),
                row["lm_max_mm"].get<double>());
    EXPECT_LE(row["lm_mean_mm"].get<double>(), 0.1);
  }
  EXPECT_TRUE(found) << log_;
}

TEST_F(RoomCalibration, RoomWand8ThenTheLFrameGivesTheSimulatorsRigAndTracksToAFifthOfAMillimetre) {
  ASSERT_EQ(
      Run({"sim", "--scenario", "builtin:room-wand-8", "--fps", "2", "--out", P("wand")}, 300), 0)
      << log_;
  ASSERT_EQ(Run({"calibrate", "wand", "--images", P("wand"), "--intrinsics", P("wand/rig.yaml"),
                 "--noise", "0.05", "--out", P("wand-rig.yaml"), "--coverage-png",
                 P("coverage.png"), "--json"}),
            0)
      << log_;
  const nlohmann::json wj = Json();
  ASSERT_TRUE(wj.is_object()) << log_;
  EXPECT_EQ(wj.value("coverage_png", ""), P("coverage.png"));
  EXPECT_EQ(ReadAll(P("coverage.png")).substr(0, 4), "\x89PNG");
  std::printf("wand: rms %.4f px, length error rms %.4f mm over %d frames\n",
              wj["rms_px"].get<double>(), wj["wand_length_error_rms_mm"].get<double>(),
              wj["frames"].get<int>());
  EXPECT_LE(wj["wand_length_error_rms_mm"].get<double>(), 0.1);
  ASSERT_EQ(
      Run({"sim", "--scenario", "builtin:room-lframe-8", "--frames", "3", "--out", P("lframe")}), 0)
      << log_;
  ASSERT_EQ(Run({"calibrate", "world", "--rig", P("wand-rig.yaml"), "--lframe-images", P("lframe"),
                 "--out", P("room-rig.yaml")}),
            0)
      << log_;
  ASSERT_EQ(Run({"rig", "compare", P("room-rig.yaml"), P("wand/rig.yaml"), "--json"}), 0) << log_;
  const nlohmann::json cj = Json();
  ASSERT_TRUE(cj.is_object()) << log_;
  std::printf("rig vs truth: worst centre %.4f mm, worst orientation %.5f deg\n",
              cj["worst_center_error_mm"].get<double>(),
              cj["worst_rotation_error_deg"].get<double>());
  EXPECT_LT(cj["worst_center_error_mm"].get<double>(), 1.0);
  EXPECT_LT(cj["worst_rotation_error_deg"].get<double>(), 0.02);

  ASSERT_EQ(
      Run({"sim", "--scenario", "builtin:room-markers-8", "--frames", "20", "--out", P("markers")}),
      0)
      << log_;
  ASSERT_EQ(Run({"track", "--source", "dir:" + P("markers"), "--rig", P("room-rig.yaml"), "--out",
                 P("tracks"), "--json"}),
            0)
      << log_;
  const nlohmann::json tj = Json();
  ASSERT_TRUE(tj.is_object()) << log_;
  std::printf("track with the calibrated rig: rmse %.4f mm, coverage %.3f\n",
              tj["rmse_mm"].get<double>(), tj["coverage"].get<double>());
  EXPECT_LE(tj["rmse_mm"].get<double>(), 0.2);
  EXPECT_GE(tj["coverage"].get<double>(), 0.99);
}

}  // namespace
}  // namespace ocelli
