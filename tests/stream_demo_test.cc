// The live stream as another program sees it: `ocelli demo` streams while three separate
// subscriber processes read it (the Python example on the JSON endpoint, the C++ example
// on the protobuf endpoint, liblo's oscdump on OSC). Ground truth is the demo's own
// tracks.csv: every frame set the subscribers got must hold exactly its rows.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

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

// A port the OS says is free now (TCP or UDP), for a child to bind right after.
int FreePort(int type) {
  const int fd = ::socket(AF_INET, type, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t len = sizeof(a);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
    ::close(fd);
    return -1;
  }
  ::close(fd);
  return ntohs(a.sin_port);
}

using Key = std::pair<int64_t, int64_t>;  // frame, marker id

TEST(StreamDemo, SubscriberProcessesGetEveryFrameSetAsTracksCsvHasIt) {
  ASSERT_TRUE(fs::exists("/usr/bin/python3")) << "scripts/install-deps installs python3-zmq";
  ASSERT_TRUE(fs::exists("/usr/bin/oscdump")) << "scripts/install-deps installs liblo-tools";
  const fs::path dir = fs::temp_directory_path() / ("ocelli_stream_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const int pb_port = FreePort(SOCK_STREAM), json_port = FreePort(SOCK_STREAM),
            osc_port = FreePort(SOCK_DGRAM);
  ASSERT_GT(pb_port, 0);
  ASSERT_GT(json_port, 0);
  ASSERT_GT(osc_port, 0);
  const std::string pb = "tcp://127.0.0.1:" + std::to_string(pb_port);
  const std::string json = "tcp://127.0.0.1:" + std::to_string(json_port);
  // The subscribers first: ZeroMQ connects once the main binds, long before the nodes
  // have registered and the first trigger goes out.
  Result<ChildProcess> py = ChildProcess::Spawn(
      {"/usr/bin/python3", std::string(OCELLI_SOURCE_DIR) + "/examples/stream/stream_client.py",
       json, "--csv", (dir / "python.csv").string(), "--idle", "3", "--quiet"},
      (dir / "python.log").string());
  ASSERT_TRUE(py.ok()) << py.status().message();
  Result<ChildProcess> cpp =
      ChildProcess::Spawn({OCELLI_STREAM_CLIENT_EXAMPLE, pb, "20"}, (dir / "cpp.log").string());
  ASSERT_TRUE(cpp.ok()) << cpp.status().message();
  Result<ChildProcess> osc = ChildProcess::Spawn(
      {"/usr/bin/oscdump", "-L", std::to_string(osc_port)}, (dir / "osc.log").string());
  ASSERT_TRUE(osc.ok()) << osc.status().message();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));

  Result<ChildProcess> demo =
      ChildProcess::Spawn({OCELLI_EXE, "demo", "--headless", "--duration", "4", "--cluster-port",
                           "0", "--out", (dir / "run").string(), "--stream", pb, "--stream-json",
                           json, "--osc", "127.0.0.1:" + std::to_string(osc_port)},
                          (dir / "demo.log").string());
  ASSERT_TRUE(demo.ok()) << demo.status().message();
  ASSERT_EQ(demo->Wait(180), 0) << ReadAll(dir / "demo.log");
  ASSERT_EQ(py->Wait(30), 0) << ReadAll(dir / "python.log");
  ASSERT_EQ(cpp->Wait(10), 0) << ReadAll(dir / "cpp.log");
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  osc->Signal(SIGTERM);
  osc->Wait(5);

  Result<std::vector<TrackRow>> tracks = ReadTracksCsv((dir / "run/tracks.csv").string());
  ASSERT_TRUE(tracks.ok()) << tracks.status().message();
  ASSERT_GT(tracks->size(), 200u);  // 4 s at 30 frame sets/s, 3 markers
  std::map<Key, TrackRow> truth;
  for (const TrackRow& r : *tracks) truth[{r.frame, r.id}] = r;

  // Python, JSON: full double precision, so equal to tracks.csv's 10 decimals.
  Result<std::vector<TrackRow>> got = ReadTracksCsv((dir / "python.csv").string());
  ASSERT_TRUE(got.ok()) << got.status().message();
  EXPECT_EQ(got->size(), tracks->size());
  for (const TrackRow& r : *got) {
    auto it = truth.find({r.frame, r.id});
    ASSERT_NE(it, truth.end()) << "frame " << r.frame << " marker " << r.id << " not in tracks.csv";
    EXPECT_NEAR(r.time_s, it->second.time_s, 1e-9);
    EXPECT_NEAR(r.p_mm.x(), it->second.p_mm.x(), 1e-8);
    EXPECT_NEAR(r.p_mm.y(), it->second.p_mm.y(), 1e-8);
    EXPECT_NEAR(r.p_mm.z(), it->second.p_mm.z(), 1e-8);
    EXPECT_EQ(r.n_cameras, it->second.n_cameras);
  }

  // C++, protobuf: the first 20 frame sets, 3 markers each, positions to 4 decimals.
  std::istringstream cpp_out(ReadAll(dir / "cpp.log"));
  std::string line;
  int cpp_frames = 0;
  while (std::getline(cpp_out, line)) {
    long long frame = -1;
    if (std::sscanf(line.c_str(), "frame %lld", &frame) != 1) continue;
    EXPECT_EQ(frame, cpp_frames) << line;
    for (const auto& [key, row] : truth) {
      if (key.first != frame) continue;
      char want[96];
      std::snprintf(want, sizeof(want), " %lld:(%.4f, %.4f, %.4f)",
                    static_cast<long long>(key.second), row.p_mm.x(), row.p_mm.y(), row.p_mm.z());
      EXPECT_NE(line.find(want), std::string::npos) << line << " lacks" << want;
    }
    ++cpp_frames;
  }
  EXPECT_EQ(cpp_frames, 20);

  // OSC: 32-bit floats, printed by oscdump with 6 decimals.
  std::istringstream osc_out(ReadAll(dir / "osc.log"));
  int64_t frame = -1;
  size_t osc_markers = 0;
  while (std::getline(osc_out, line)) {
    std::istringstream f(line);
    std::string stamp, address, types;
    f >> stamp >> address >> types;
    if (address == "/ocelli/frame") {
      f >> frame;
    } else if (address == "/ocelli/marker") {
      int64_t id = -1;
      double x = 0, y = 0, z = 0;
      int predicted = 0;
      f >> id >> x >> y >> z >> predicted;
      if (predicted) continue;
      auto it = truth.find({frame, id});
      ASSERT_NE(it, truth.end()) << line;
      EXPECT_NEAR(x, it->second.p_mm.x(), 1e-4) << line;
      EXPECT_NEAR(y, it->second.p_mm.y(), 1e-4) << line;
      EXPECT_NEAR(z, it->second.p_mm.z(), 1e-4) << line;
      ++osc_markers;
    }
  }
  EXPECT_EQ(osc_markers, tracks->size());
  fs::remove_all(dir);
}

}  // namespace
}  // namespace ocelli
