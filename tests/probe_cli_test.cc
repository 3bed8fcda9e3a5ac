// `ocelli probe` as a user runs it (docs/probe.md): the simulated stylus through pivot,
// touch and fit, each scored against the scenario's truth by the command itself, and the
// inputs it must refuse with exit 2 and the file, line or flag named.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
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

class ProbeCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("ocelli_probe_cli_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path P(const std::string& name) const { return dir_ / name; }
  // Exit code; stdout to out.txt, stderr to err.txt.
  int Run(const std::vector<std::string>& args) {
    std::vector<std::string> argv = {"/bin/sh", "-c", ""};
    std::string cmd = std::string("'") + OCELLI_EXE + "'";
    for (const std::string& a : args) cmd += " '" + a + "'";
    argv[2] = cmd + " >'" + P("out.txt").string() + "' 2>'" + P("err.txt").string() + "'";
    Result<ChildProcess> c = ChildProcess::Spawn(argv, P("log.txt").string());
    if (!c.ok()) return -1;
    return c->Wait(120);
  }
  nlohmann::json Json() { return nlohmann::json::parse(ReadAll(P("out.txt"))); }
  std::string Err() { return ReadAll(P("err.txt")); }
  fs::path dir_;
};

TEST_F(ProbeCli, PivotTouchFitOnTheSimulatedStylus) {
  ASSERT_EQ(Run({"probe", "pivot", "--source", "sim:builtin:stylus-pivot", "--out",
                 P("tip.yaml").string(), "--json"}),
            0)
      << Err();
  nlohmann::json j = Json();
  EXPECT_LE(j["tip_error_mm"].get<double>(), 0.1);
  EXPECT_EQ(j["tip_radius_mm"].get<double>(), 3.0);  // the simulated ball's
  ASSERT_EQ(Run({"probe", "touch", "--source", "sim:builtin:stylus-sphere-50", "--tip",
                 P("tip.yaml").string(), "--out", P("touches.csv").string(), "--json"}),
            0)
      << Err();
  j = Json();
  EXPECT_EQ(j["touches"].get<int>(), 12);
  EXPECT_EQ(j["matched_touches"].get<int>(), 12);
  EXPECT_LE(j["touch_error_rms_mm"].get<double>(), 0.15);
  ASSERT_EQ(Run({"probe", "fit", "--points", P("touches.csv").string(), "--feature", "sphere",
                 "--tip", P("tip.yaml").string(), "--json"}),
            0)
      << Err();
  j = Json();
  ASSERT_EQ(j["features"].size(), 1u);
  EXPECT_NEAR(j["features"][0]["radius_mm"].get<double>(), 25.0, 0.05);  // 50 mm diameter
  EXPECT_EQ(j["features"][0]["stylus"], "outside");
  // Two features of one file and their relation; the text form. (Touches 6-11 alone are
  // one ring: coplanar, no unique sphere.)
  ASSERT_EQ(Run({"probe", "fit", "--points", P("touches.csv").string(), "--feature", "sphere:0-5",
                 "--feature", "sphere:5-11", "--tip-radius", "3"}),
            0)
      << Err();
  const std::string text = ReadAll(P("out.txt"));
  EXPECT_NE(text.find("[0]-[1] point-point: distance"), std::string::npos) << text;
}

// From a running cluster: `ocelli demo` (a main and nodes on loopback) tracks the pivot
// scenario in real time and streams it; the probe listens to the stream.
TEST_F(ProbeCli, PivotFromALiveStream) {
  const std::string endpoint = "tcp://127.0.0.1:" + std::to_string(20000 + ::getpid() % 20000);
  Result<ChildProcess> demo =
      ChildProcess::Spawn({OCELLI_EXE, "demo", "--headless", "--scenario", "builtin:stylus-pivot",
                           "--stream", endpoint, "--duration", "10"},
                          P("demo.txt").string());
  ASSERT_TRUE(demo.ok()) << demo.status().message();
  // 8 s from the first frame set the probe receives, however long the cluster takes to
  // start on a loaded machine.
  ASSERT_EQ(Run({"probe", "pivot", "--from", endpoint, "--listen-s", "8", "--out",
                 P("tip.yaml").string(), "--json"}),
            0)
      << Err() << ReadAll(P("demo.txt"));
  const nlohmann::json j = Json();
  // ~240 frame sets in 8 s at 30/s; a loaded machine drops some (the cluster runs in real
  // time), badly fitted poses are left out: enough remain for the spread check.
  EXPECT_GE(j["poses"].get<int>(), 30) << j.dump();
  const std::vector<double> tip = j["tip_in_body_mm"].get<std::vector<double>>();
  EXPECT_LE(std::hypot(tip[0], tip[1], tip[2] + 120), 0.1);  // the design's tip (0, 0, -120)
  EXPECT_EQ(demo->Wait(30), 0) << ReadAll(P("demo.txt"));
}

TEST_F(ProbeCli, BadInputIsRefusedWithItsPlace) {
  std::ofstream(P("bad.csv")) << "x_mm,y_mm,z_mm\n1,2,3\n4,five,6\n";
  EXPECT_EQ(Run({"probe", "fit", "--points", P("bad.csv").string(), "--feature", "plane"}), 2);
  EXPECT_NE(Err().find("bad.csv:3: field 'y_mm' is not a finite number"), std::string::npos)
      << Err();
  std::ofstream(P("good.csv")) << "x,y,z\n0,0,0\n1,0,0\n0,1,0\n";
  EXPECT_EQ(Run({"probe", "fit", "--points", P("good.csv").string(), "--feature", "cone"}), 2);
  EXPECT_NE(Err().find("unknown feature 'cone'"), std::string::npos) << Err();
  std::ofstream(P("tip.yaml")) << "body: stylus\ntip_in_body_mm: [0, 0]\n";
  EXPECT_EQ(Run({"probe", "touch", "--source", "sim:builtin:stylus-sphere-50", "--tip",
                 P("tip.yaml").string(), "--out", P("t.csv").string()}),
            2);
  EXPECT_TRUE(std::regex_search(Err(), std::regex("tip.yaml:2: tip_in_body_mm"))) << Err();
  EXPECT_FALSE(fs::exists(P("t.csv")));
  std::ofstream(P("bodies.csv"))
      << "frame,time_s,body,x_mm,y_mm,z_mm,qw,qx,qy,qz,rmse_mm,n_markers\n"
      << "0,0,stylus,1,2,3,1,0,0,0,0.01,4\n"
      << "1,x,stylus,1,2,3,1,0,0,0,0.01,4\n";
  EXPECT_EQ(Run({"probe", "pivot", "--bodies-csv", P("bodies.csv").string(), "--out",
                 P("tip2.yaml").string()}),
            2);
  EXPECT_NE(Err().find("bodies.csv:3:"), std::string::npos) << Err();
  EXPECT_EQ(Run({"probe", "pivot", "--out", P("tip2.yaml").string()}), 2);
  EXPECT_NE(Err().find("give one of --bodies-csv FILE, --source SRC or --from tcp://..."),
            std::string::npos)
      << Err();
  EXPECT_FALSE(fs::exists(P("tip2.yaml")));
}

}  // namespace
}  // namespace ocelli
