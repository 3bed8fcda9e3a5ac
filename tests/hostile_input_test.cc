// The command as a careless user or an attacker runs it: every value out of bounds, every
// input that is not what it claims, gives exit 2 and one line naming the file, line or
// flag, at once (a case that hangs fails on the wait) and without writing an output. The
// last cases check that the runs that should work still do.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <regex>
#include <sstream>

#include "ocelli/camera/rig.h"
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

void WriteFile(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::trunc | std::ios::binary);
  out << text;
}

class HostileInput : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ =
        new fs::path(fs::temp_directory_path() / ("ocelli_hostile_" + std::to_string(::getpid())));
    fs::remove_all(*dir_);
    fs::create_directories(*dir_);
    // A small frame folder with its rig (the simulator's), used by several cases.
    ASSERT_EQ(Run({"sim", "--scenario", "builtin:paper-circle-xy-3", "--frames", "3", "--out",
                   (*dir_ / "frames").string()}),
              0)
        << ReadAll(Log());
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }
  static fs::path Log() { return *dir_ / "log.txt"; }
  static fs::path Path(const std::string& name) { return *dir_ / name; }
  static std::string Rig() { return (*dir_ / "frames/rig.yaml").string(); }

  static int Run(const std::vector<std::string>& args) {
    std::vector<std::string> argv = {OCELLI_EXE};
    argv.insert(argv.end(), args.begin(), args.end());
    fs::remove(Log());
    Result<ChildProcess> c = ChildProcess::Spawn(argv, Log().string());
    if (!c.ok()) return -1;
    const int rc = c->Wait(60);  // -1: it hung (the child is killed when `c` goes)
    return rc;
  }

  // Exit 2, the message (a regular expression) on stderr, nothing at `out`.
  void ExpectRefused(const std::vector<std::string>& args, const std::string& message,
                     const std::string& out = "") {
    const int rc = Run(args);
    const std::string log = ReadAll(Log());
    EXPECT_EQ(rc, 2) << log;
    EXPECT_TRUE(std::regex_search(log, std::regex(message))) << "wanted /" << message << "/ in\n"
                                                             << log;
    EXPECT_EQ(log.find("internal error"), std::string::npos) << log;
    if (!out.empty()) {
      EXPECT_FALSE(fs::exists(out)) << out;
    }
  }

  // A detections table with `rows` after the header.
  std::string Detections(const std::string& name, const std::string& rows) {
    WriteFile(Path(name), "frame,camera,u_px,v_px,radius_px,score\n" + rows);
    return "detections:" + Path(name).string();
  }

  static fs::path* dir_;
};

fs::path* HostileInput::dir_ = nullptr;

// One detection at frame 1e9 would have the tracker walk a billion empty frames.
TEST_F(HostileInput, FrameNumbersAreBounded) {
  ExpectRefused({"track", "--source", Detections("far.csv", "1000000000,0,10,10,3,1\n"), "--rig",
                 Rig(), "--out", Path("out_far").string()},
                "far.csv:2: field 'frame' is 1000000000, beyond the limit 9999999",
                Path("out_far").string());
  ExpectRefused(
      {"track", "--source", Detections("neg.csv", "0,0,10,10,3,1\n-1,0,5,5,3,1\n"), "--rig", Rig()},
      "neg.csv:3: field 'frame' is negative");
}

TEST_F(HostileInput, DetectionsNamedWhenTheyCannotBeRight) {
  ExpectRefused({"track", "--source", Detections("cam.csv", "0,9,10,10,3,1\n"), "--rig", Rig()},
                "cam.csv: frame 0: camera 9 is not in the rig");
  ExpectRefused({"track", "--source", Detections("dup.csv", "0,0,10,10,3,1\n0,0,10,10,3,1\n"),
                 "--rig", Rig()},
                "dup.csv: frame 0 camera 0: the same detection given twice");
  std::string many;
  for (int i = 0; i < 10001; ++i)
    many += "0,0," + std::to_string(i % 640) + "," + std::to_string(i / 640) + ",3,1\n";
  ExpectRefused({"track", "--source", Detections("many.csv", many), "--rig", Rig()},
                "many.csv: frame 0 camera 0: more than 10000 detections in one image");
}

// duration_s 1e9 once wrapped the frame count ("wrote -2147483647 frames", exit 0).
TEST_F(HostileInput, DurationsAreBounded) {
  WriteFile(Path("long.yaml"), "base: builtin:paper-circle-xy-3\nduration_s: 1e9\n");
  ExpectRefused(
      {"sim", "--scenario", Path("long.yaml").string(), "--out", Path("sim_long").string()},
      "more than 10000000 frames", Path("sim_long").string());
  ExpectRefused({"track", "--source", "sim:" + Path("long.yaml").string()},
                "more than 10000000 frames");
}

TEST_F(HostileInput, RigsAreBounded) {
  // 40000 x 40000 px: every stage would allocate gigabytes per frame.
  std::string text = ReadAll(Rig());
  text = std::regex_replace(text, std::regex("image_width: \\d+"), "image_width: 40000");
  text = std::regex_replace(text, std::regex("image_height: \\d+"), "image_height: 40000");
  WriteFile(Path("huge.yaml"), text);
  ExpectRefused({"rig", "check", Path("huge.yaml").string()}, "larger than 16384 pixels a side");
  // 65 cameras: the triangulation's camera masks hold 64.
  Result<ocelli::Rig> rig = ReadRig(Rig());
  ASSERT_TRUE(rig.ok());
  ocelli::Rig big;
  for (int k = 0; k < 65; ++k) {
    big.cameras.push_back(rig->cameras[0]);
    big.cameras.back().camera_id = CameraId(k);
  }
  ASSERT_TRUE(WriteRig(Path("many.yaml").string(), big).ok());
  ExpectRefused({"rig", "check", Path("many.yaml").string()}, "65 cameras, at most 64");
}

// A PNG whose header claims 65535 x 65535 pixels once ended in OpenCV's internal check.
TEST_F(HostileInput, AnImageHeaderOfAbsurdSizeIsAnUnreadableImage) {
  fs::create_directories(Path("png/cam0"));
  fs::copy_file(Rig(), Path("png/rig.yaml"), fs::copy_options::overwrite_existing);
  // Signature, then IHDR 65535 x 65535 8-bit grey with its CRC (what OpenCV reads first).
  const unsigned char png[] = {0x89, 'P',  'N', 'G', '\r', '\n', 0x1a, '\n', 0,    0,    0,
                               13,   'I',  'H', 'D', 'R',  0,    0,    0xff, 0xff, 0,    0,
                               0xff, 0xff, 8,   0,   0,    0,    0,    0x93, 0x6e, 0x86, 0x8c};
  WriteFile(Path("png/cam0/000000.png"),
            std::string(reinterpret_cast<const char*>(png), sizeof png));
  ExpectRefused(
      {"track", "--source", "dir:" + Path("png").string(), "--out", Path("png_out").string()},
      "000000.png: not a readable image", Path("png_out").string());
  ExpectRefused({"detect", "--in", Path("png").string(), "--out", Path("png.csv").string()},
                "000000.png: cannot read the image", Path("png.csv").string());
}

TEST_F(HostileInput, FlagsAreBoundedAndNamed) {
  const std::vector<std::string> track = {"track", "--source", "sim:builtin:paper-circle-xy-3"};
  auto with = [&](std::vector<std::string> extra) {
    std::vector<std::string> a = track;
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  for (const char* fps : {"0", "-30", "nan", "inf"}) ExpectRefused(with({"--fps", fps}), "--fps");
  ExpectRefused(with({"--frames", "-5"}), "--frames");
  ExpectRefused(with({"--sphere-radius", "nan"}), "--sphere-radius");
  ExpectRefused(with({"--formats", "csv,xyz", "--out", Path("fmt").string()}),
                "--formats: unknown output format 'xyz'", Path("fmt").string());
  WriteFile(Path("a_file"), "x");
  ExpectRefused(with({"--out", (Path("a_file") / "out").string()}), "a_file.*is a file");
  ExpectRefused({"detect", "--in", (*dir_ / "frames").string(), "--out", Path("d.csv").string(),
                 "--threshold", "fixed", "--fixed-threshold", "1000"},
                "--fixed-threshold must be a grey level 0..254", Path("d.csv").string());
  ExpectRefused({"demo", "--headless", "--duration", "nan"}, "--duration");
}

// A wand of 2 (0,L) or 3 (0,A,B) markers; anything else is named before any frame is read.
TEST_F(HostileInput, WandDefinitionsAreNamed) {
  const std::string csv = Detections("wand.csv", "0,0,10,10,3,1\n");
  const std::string dets = csv.substr(csv.find(':') + 1);
  const std::string out = Path("wand-rig.yaml").string();
  auto wand = [&](const std::string& w) {
    return std::vector<std::string>{"calibrate",    "wand", "--detections", dets,
                                    "--intrinsics", Rig(),  "--wand",       w,
                                    "--out",        out};
  };
  ExpectRefused(wand("0,100,200,500"),
                "--wand '0,100,200,500': 4 marker positions given: a wand has 2", out);
  ExpectRefused(wand("500"), "--wand '500': 1 marker positions given", out);
  ExpectRefused(wand("0,-500"), "--wand '0,-500': a 2-marker wand's length .* must be > 0", out);
  ExpectRefused(wand("0,500,165"), "--wand '0,500,165': .*0 < A < B", out);
  ExpectRefused(wand("0,250,500"), "--wand '0,250,500': the middle marker is too near", out);
  ExpectRefused(wand("10,500"), "--wand '10,500': the first marker must be at 0", out);
  ExpectRefused(wand("0,inf"), "--wand '0,inf': .*finite", out);
  ExpectRefused(wand("0,500mm"), "--wand '0,500mm': not a number list", out);
}

// A FIFO would block the open until someone writes; a folder is no file.
TEST_F(HostileInput, InputsMustBeRegularFiles) {
  ASSERT_EQ(::mkfifo(Path("fifo.csv").c_str(), 0600), 0);
  ExpectRefused({"track", "--source", "detections:" + Path("fifo.csv").string(), "--rig", Rig()},
                "fifo.csv: is a FIFO, not a regular file");
  ExpectRefused({"track", "--source", Detections("ok.csv", "0,0,10,10,3,1\n"), "--rig",
                 Path("fifo.csv").string()},
                "fifo.csv: is a FIFO, not a regular file");
  ExpectRefused({"main", "--config", Path("fifo.csv").string()}, "is a FIFO");
  ExpectRefused({"main", "--config", dir_->string()}, "is a folder, not a file");
  ExpectRefused({"node", "--config", dir_->string()}, "is a folder, not a file");
  ExpectRefused({"rig", "check", dir_->string()}, "is a folder, not a file");
}

// A used folder is not silently mixed with (or overwritten by) a new run.
TEST_F(HostileInput, UsedOutputFoldersNeedForce) {
  const std::vector<std::string> track = {
      "track", "--source",           "sim:builtin:paper-circle-xy-3", "--frames", "3",
      "--out", Path("used").string()};
  ASSERT_EQ(Run(track), 0) << ReadAll(Log());
  const auto before = fs::last_write_time(Path("used/tracks.csv"));
  ExpectRefused(track, "holds the outputs of an earlier run .tracks.csv.; .* --force");
  EXPECT_EQ(fs::last_write_time(Path("used/tracks.csv")), before);
  std::vector<std::string> forced = track;
  forced.push_back("--force");
  EXPECT_EQ(Run(forced), 0) << ReadAll(Log());
  // The simulator: a shorter run into a used folder would leave the old run's later frames.
  ExpectRefused({"sim", "--scenario", "builtin:paper-circle-xy-3", "--frames", "2", "--out",
                 (*dir_ / "frames").string()},
                "is not empty .* --force");
  EXPECT_TRUE(fs::exists(*dir_ / "frames/cam0/000002.png"));
  ASSERT_EQ(Run({"sim", "--scenario", "builtin:paper-circle-xy-3", "--frames", "2", "--out",
                 Path("frames2").string()}),
            0);
  ASSERT_EQ(Run({"sim", "--scenario", "builtin:paper-circle-xy-3", "--frames", "1", "--out",
                 Path("frames2").string(), "--force"}),
            0)
      << ReadAll(Log());
  EXPECT_FALSE(fs::exists(Path("frames2/cam0/000001.png")));  // the old run's frame is gone
}

// Rigid bodies: a design the identifier could not use, a bodies file that is not one, a
// recording without the markers asked for: exit 2, the reason, nothing written.
TEST_F(HostileInput, BodyDesignsAndFiles) {
  const std::string square = Path("square.yaml").string();
  WriteFile(square,
            "bodies:\n  - name: sq\n    markers_mm: [[0, 0, 0], [100, 0, 0], [100, 100, 0], "
            "[0, 100, 0]]\n");
  ExpectRefused({"track", "--source", "sim:builtin:body-occluded-1", "--bodies", square, "--out",
                 Path("sq_out").string()},
                "square.yaml:2: .*symmetric", Path("sq_out").string());
  const std::string garbage = Path("garbage.yaml").string();
  WriteFile(garbage, "bodies: 7\n");
  ExpectRefused({"track", "--source", "sim:builtin:body-occluded-1", "--bodies", garbage, "--out",
                 Path("g_out").string()},
                "garbage.yaml:1: bodies: expected a list", Path("g_out").string());
  ExpectRefused({"track", "--source", "sim:builtin:paper-circle-xy-3", "--bodies", "scenario",
                 "--out", Path("n_out").string()},
                "no named bodies", Path("n_out").string());
  ExpectRefused({"body", "define", "--out", Path("b.yaml").string()}, "give --from",
                Path("b.yaml").string());
  ExpectRefused({"body", "define", "--from", Path("missing.csv").string(), "--frame", "0",
                 "--markers", "1,2,3", "--name", "a", "--out", Path("b.yaml").string()},
                "missing.csv", Path("b.yaml").string());
  ExpectRefused({"body", "define", "--from-scenario", "builtin:paper-circle-xy-3", "--out",
                 Path("b.yaml").string()},
                "no named bodies", Path("b.yaml").string());
}

}  // namespace
}  // namespace ocelli
