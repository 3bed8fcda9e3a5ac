// The default sphere centre on both kinds of target, end to end with `ocelli track`:
// paper-helix-z-3 as built in (retro-reflective) and with the lit_ball look (a matte ball lit
// by one lamp, 20 % ambient). With the weighted centroid the lit balls are tracked 1.66 mm
// off (the centroid leans to the light by 1.3 px), with the edge fit alone 0.026 mm; the
// default (`auto`: for unevenly lit blobs the edge fit refined by the shaded-sphere fit) gives
// 0.008-0.009 mm (0.007 mm under a lamp from the other side with 35 % ambient), the
// retro-reflective scene the centroid's 0.0064 mm.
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

class LitBall : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("ocelli_lit_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // `ocelli track --json` on `source` with `extra` flags: its JSON object.
  nlohmann::json Track(const std::string& source, const std::vector<std::string>& extra = {}) {
    std::vector<std::string> argv = {OCELLI_EXE,
                                     "track",
                                     "--source",
                                     source,
                                     "--json",
                                     "--out",
                                     (dir_ / ("out" + std::to_string(runs_++))).string()};
    argv.insert(argv.end(), extra.begin(), extra.end());
    const std::string log = (dir_ / "log.txt").string();
    Result<ChildProcess> c = ChildProcess::Spawn(argv, log);
    if (!c.ok() || c->Wait(120) != 0) return nlohmann::json();
    std::ifstream in(log);
    std::string line, last;
    while (std::getline(in, line)) {
      if (!line.empty() && line[0] == '{') last = line;
    }
    return nlohmann::json::parse(last, nullptr, false);
  }

  fs::path dir_;
  int runs_ = 0;
};

TEST_F(LitBall, DefaultCentreTracksLitAndRetroReflectiveBallsWithoutBias) {
  const fs::path lit = dir_ / "helix-lit.yaml";
  std::ofstream(lit) << "base: builtin:paper-helix-z-3\nrender: {appearance: lit_ball}\n";
  const nlohmann::json l = Track("sim:" + lit.string());
  ASSERT_TRUE(l.is_object());
  std::printf("lit ball, defaults: rmse %.4f mm, max %.4f mm\n", l["rmse_mm"].get<double>(),
              l["max_error_mm"].get<double>());
  EXPECT_EQ(l["coverage"].get<double>(), 1.0);
  EXPECT_LE(l["rmse_mm"].get<double>(), 0.02);

  // Another lamp (from the right, more ambient light): the fit is not tuned to one scene.
  const fs::path lit2 = dir_ / "helix-lit2.yaml";
  std::ofstream(lit2) << "base: builtin:paper-helix-z-3\nrender: {appearance: lit_ball, "
                         "light_in_cam: [0.6, -0.2, -1], ambient: 0.35}\n";
  const nlohmann::json l2 = Track("sim:" + lit2.string());
  ASSERT_TRUE(l2.is_object());
  std::printf("lit ball, other lamp, defaults: rmse %.4f mm, max %.4f mm\n",
              l2["rmse_mm"].get<double>(), l2["max_error_mm"].get<double>());
  EXPECT_EQ(l2["coverage"].get<double>(), 1.0);
  EXPECT_LE(l2["rmse_mm"].get<double>(), 0.02);

  const nlohmann::json r = Track("sim:builtin:paper-helix-z-3");
  const nlohmann::json rc = Track("sim:builtin:paper-helix-z-3", {"--center", "centroid"});
  ASSERT_TRUE(r.is_object() && rc.is_object());
  std::printf("retro-reflective: defaults %.5f mm, centroid %.5f mm\n", r["rmse_mm"].get<double>(),
              rc["rmse_mm"].get<double>());
  EXPECT_LE(r["rmse_mm"].get<double>(), rc["rmse_mm"].get<double>() * 1.02);
}

}  // namespace
}  // namespace ocelli
