// `ocelli stream listen ENDPOINT`: subscribes to a running main's live stream
// (docs/stream.md) and prints what arrives, writes it as tracks.csv rows, or measures it
// (frame sets received, gaps, latency from the main's publish to here on one host).
#include <spdlog/spdlog.h>

#include <atomic>
#include <csignal>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "ocelli/app/run_tracking.h"
#include "ocelli/exe/command.h"
#include "ocelli/io/track_files.h"
#include "ocelli/stream/stream_client.h"
#include "ocelli/util/stats.h"
#include "ocelli/util/time.h"

namespace ocelli {
namespace {

std::atomic<bool> g_listen_stop{false};

struct ListenArgs {
  std::string endpoint;
  std::string format = "protobuf";
  int64_t frames = 0;
  double seconds = 0;
  double idle_s = 0;
  std::string csv;
  std::string key;
  std::string server_key;
  bool quiet = false;
  bool json = false;
};

int Listen(const ListenArgs& a) {
  StreamClientOptions o;
  o.endpoint = a.endpoint;
  o.json = a.format == "json";
  if (!a.key.empty() || !a.server_key.empty()) {
    if (a.key.empty() || a.server_key.empty()) {
      std::cerr << "ocelli stream listen: CURVE needs both --key and --server-key\n";
      return kExitBadInput;
    }
    Result<CurveKeyPair> keys = ReadKeyPair(a.key);
    Result<std::string> server = ReadPublicKey(a.server_key);
    if (!keys.ok() || !server.ok()) {
      std::cerr << "ocelli stream listen: "
                << (keys.ok() ? server.status().message() : keys.status().message()) << "\n";
      return kExitBadInput;
    }
    o.keys = *keys;
    o.server_public_z85 = *server;
  }
  Result<std::unique_ptr<StreamClient>> client = StreamClient::Connect(o);
  if (!client.ok()) {
    std::cerr << "ocelli stream listen: " << client.status().message() << "\n";
    return kExitBadInput;
  }
  std::ofstream csv;
  if (!a.csv.empty()) {
    csv.open(a.csv, std::ios::trunc);
    if (!csv) {
      std::cerr << "ocelli stream listen: " << a.csv << ": cannot write\n";
      return kExitBadInput;
    }
    csv << "frame,time_s,id,x_mm,y_mm,z_mm,n_cameras,residual_px\n";
  }
  std::signal(SIGINT, [](int) { g_listen_stop = true; });
  std::signal(SIGTERM, [](int) { g_listen_stop = true; });
  const int64_t start = MonotonicNs();
  int64_t last_message = start, received = 0, gaps = 0, missed = 0, bad = 0, prev = -1, first = -1;
  std::vector<double> latency_ms;
  while (!g_listen_stop) {
    const int64_t now = MonotonicNs();
    if (a.seconds > 0 && now - start > a.seconds * 1e9) break;
    if (a.idle_s > 0 && received > 0 && now - last_message > a.idle_s * 1e9) break;
    Result<std::optional<StreamFrameData>> r = (*client)->Receive(100);
    if (!r.ok()) {
      if (++bad <= 3) std::cerr << "ocelli stream listen: " << r.status().message() << "\n";
      continue;
    }
    if (!r->has_value()) continue;
    const StreamFrameData& f = **r;
    const int64_t got = MonotonicNs();
    last_message = got;
    ++received;
    // CLOCK_MONOTONIC is one clock for every process of a host: the difference is the
    // publish-to-here latency when the main runs on this machine.
    if (f.sent_monotonic_ns > 0) latency_ms.push_back((got - f.sent_monotonic_ns) * 1e-6);
    if (prev >= 0 && f.frame != prev + 1) {
      ++gaps;
      missed += std::max<int64_t>(0, f.frame - prev - 1);
    }
    prev = f.frame;
    if (first < 0) first = f.frame;
    if (csv.is_open()) {
      std::vector<TrackRow> rows;
      AppendTrackRows(f.frame, f.time_s, f.tracked.markers, &rows);
      for (const TrackRow& row : rows) {
        const std::string line = TrackCsvLine(row);
        // The first 8 columns: the raw point as tracks.csv has it.
        size_t cut = 0;
        for (int commas = 0; cut < line.size(); ++cut)
          if (line[cut] == ',' && ++commas == 8) break;
        csv << line.substr(0, cut) << "\n";
      }
    }
    if (!a.quiet) {
      std::cout << "frame " << f.frame << "  t " << f.time_s << " s  " << f.tracked.markers.size()
                << " markers";
      for (const Marker3d& m : f.tracked.markers) {
        std::cout << "  " << m.id.value << (m.predicted ? "~" : "") << " (" << m.p_in_world.x()
                  << ", " << m.p_in_world.y() << ", " << m.p_in_world.z() << ")";
      }
      for (const BodyPose& b : f.tracked.bodies) {
        const Eigen::Vector3d& t = b.world_from_body_translation;
        std::cout << "  body " << b.name << (b.predicted ? "~" : "") << " (" << t.x() << ", "
                  << t.y() << ", " << t.z() << ")";
      }
      std::cout << "\n";
    }
    if (a.frames > 0 && received >= a.frames) break;
  }
  if (csv.is_open()) {
    csv.close();
    if (!csv) {
      std::cerr << "ocelli stream listen: " << a.csv << ": write failed\n";
      return kExitFailure;
    }
  }
  std::sort(latency_ms.begin(), latency_ms.end());
  if (a.json) {
    nlohmann::json j;
    j["endpoint"] = a.endpoint;
    j["frame_sets_received"] = received;
    j["first_frame"] = first;
    j["last_frame"] = prev;
    j["gaps"] = gaps;
    j["frame_sets_missed"] = missed;
    j["undecodable_messages"] = bad;
    j["latency_p50_ms"] = latency_ms.empty() ? 0.0 : Percentile(latency_ms, 0.5);
    j["latency_p99_ms"] = latency_ms.empty() ? 0.0 : Percentile(latency_ms, 0.99);
    j["latency_max_ms"] = latency_ms.empty() ? 0.0 : latency_ms.back();
    std::cout << j.dump() << std::endl;
  } else {
    std::cerr << "ocelli stream listen: " << received << " frame sets, " << missed << " missed in "
              << gaps << " gaps\n";
  }
  return kExitOk;
}

std::function<int()> SetupStream(CLI::App* app) {
  auto a = std::make_shared<ListenArgs>();
  CLI::App* l = app->add_subcommand("listen", "subscribe to a main's live stream and print it");
  l->add_option("endpoint", a->endpoint, "the stream's endpoint, tcp://HOST:PORT")->required();
  l->add_option("--format", a->format, "what the endpoint sends")
      ->check(CLI::IsMember({"protobuf", "json"}))
      ->capture_default_str();
  l->add_option("--frames", a->frames, "stop after this many frame sets (0: until Ctrl-C)")
      ->check(CLI::Range(int64_t{0}, int64_t{1} << 40));
  l->add_option("--seconds", a->seconds, "stop after this long (0: until Ctrl-C)")
      ->check(FiniteIn(0, 1e7));
  l->add_option("--idle", a->idle_s, "stop when nothing came for this long after the first")
      ->check(FiniteIn(0, 1e7));
  l->add_option("--csv", a->csv, "write the markers as tracks.csv's first 8 columns");
  l->add_option("--key", a->key, "CURVE: this subscriber's key pair (ocelli keys)");
  l->add_option("--server-key", a->server_key, "CURVE: the main's public key (main.pub)");
  l->add_flag("--quiet", a->quiet, "print nothing per frame set");
  l->add_flag("--json", a->json, "print a summary (received, gaps, latency) as JSON");
  app->require_subcommand(1);
  return [=]() { return Listen(*a); };
}

OCELLI_REGISTER_COMMAND("stream", "read a running main's live stream (docs/stream.md)",
                        SetupStream);

}  // namespace
}  // namespace ocelli
