#include "ocelli/bench/stream_benchmark.h"

#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <thread>

#include "ocelli/capture/sim_source.h"
#include "ocelli/pipeline/tracker.h"
#include "ocelli/sim/scenario.h"
#include "ocelli/stream/live_stream.h"
#include "ocelli/util/process.h"
#include "ocelli/util/stats.h"
#include "ocelli/util/time.h"

namespace ocelli {
namespace {

namespace fs = std::filesystem;

struct Subscribers {
  std::vector<ChildProcess> processes;
  std::vector<std::string> logs;
};

Result<Subscribers> StartSubscribers(const std::string& exe, const std::string& endpoint, int n,
                                     const fs::path& dir, const std::string& tag) {
  Subscribers s;
  for (int i = 0; i < n; ++i) {
    const std::string log = (dir / (tag + std::to_string(i) + ".log")).string();
    Result<ChildProcess> c = ChildProcess::Spawn(
        {exe, "stream", "listen", endpoint, "--quiet", "--json", "--idle", "2"}, log);
    if (!c.ok()) return c.status();
    s.processes.push_back(std::move(*c));
    s.logs.push_back(log);
  }
  return s;
}

bool WaitForSubscribers(const LiveStream& stream, int n) {
  const int64_t end = MonotonicNs() + 20'000'000'000;
  while (MonotonicNs() < end) {
    if (stream.stats().subscribers >= n) {
      // The subscription travels after the connection: a moment for it to arrive.
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

// Each subscriber's summary line (`stream listen --json`), once it has exited.
std::vector<nlohmann::json> Summaries(Subscribers* s) {
  std::vector<nlohmann::json> out;
  for (size_t i = 0; i < s->processes.size(); ++i) {
    if (s->processes[i].Wait(30) < 0) s->processes[i].Signal(SIGKILL);
    std::ifstream in(s->logs[i]);
    std::string line;
    while (std::getline(in, line)) {
      if (!line.empty() && line[0] == '{')
        out.push_back(nlohmann::json::parse(line, nullptr, false));
    }
  }
  return out;
}

// A plaintext stream on loopback and `subscribers` processes listening to it, connected.
Result<Subscribers> StartStreamAndSubscribers(const StreamBenchmarkOptions& o, const fs::path& dir,
                                              const std::string& tag,
                                              std::unique_ptr<LiveStream>* stream) {
  LiveStreamOptions so;
  so.protobuf_endpoint = "tcp://127.0.0.1:*";
  so.insecure = true;
  Result<std::unique_ptr<LiveStream>> s = LiveStream::Start(so);
  if (!s.ok()) return s.status();
  *stream = std::move(*s);
  Result<Subscribers> subs =
      StartSubscribers(o.exe, (*stream)->endpoints()[0], o.subscribers, dir, tag);
  if (!subs.ok()) return subs.status();
  if (!WaitForSubscribers(**stream, o.subscribers))
    return Status::Internal("the subscriber processes did not connect");
  return subs;
}

}  // namespace

nlohmann::json RunStreamBenchmark(const StreamBenchmarkOptions& o) {
  auto scenario = LoadScenario("builtin:paper-helix-z-3");
  if (!scenario.ok()) return {{"error", scenario.status().message()}};
  const int frames = o.quick ? 60 : 600;
  Result<std::unique_ptr<SimSource>> source =
      SimSource::Create(std::make_shared<Scenario>(*scenario), {}, o.seed);
  if (!source.ok()) return {{"error", source.status().message()}};
  std::vector<std::vector<CapturedFrame>> rendered(frames);
  for (int k = 0; k < frames; ++k) rendered[k] = (*source)->Capture(k);
  TrackerOptions options;
  options.camera.sphere_radius_mm = scenario->bodies.front().radius_mm;
  const fs::path dir =
      fs::temp_directory_path() / ("ocelli_bench_stream_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  nlohmann::json out;
  out["scenario"] = "paper-helix-z-3 (4 cameras 640x480, 3 spheres), pre-rendered";
  out["subscriber_processes"] = o.subscribers;

  // The tracker over every frame, publishing each frame set to `stream` (null: none).
  std::vector<StreamFrameData> outputs(frames);
  auto track_all = [&](LiveStream* stream) {
    Tracker tracker(scenario->rig, options);
    Stopwatch t;
    for (int k = 0; k < frames; ++k) {
      StreamFrameData f;
      f.frame = k;
      f.time_s = rendered[k][0].time_s;
      f.cameras = static_cast<int>(rendered[k].size());
      f.tracked.markers = tracker.ProcessFrames(rendered[k], k, f.time_s);
      if (stream) stream->Publish(f);
      outputs[k] = std::move(f);
    }
    return frames / t.ElapsedSeconds();
  };

  // Throughput: runs without and with the stream alternate, so that the machine's load
  // weighs on both alike; the medians are compared.
  {
    std::unique_ptr<LiveStream> stream;
    Result<Subscribers> subs = StartStreamAndSubscribers(o, dir, "throughput", &stream);
    if (!subs.ok()) return {{"error", subs.status().message()}};
    std::vector<double> without, with;
    const int rounds = o.quick ? 2 : 5;
    track_all(nullptr);  // warm-up
    for (int r = 0; r < rounds; ++r) {
      without.push_back(track_all(nullptr));
      with.push_back(track_all(stream.get()));
    }
    const LiveStreamStats st = stream->Close();
    std::vector<nlohmann::json> summaries = Summaries(&*subs);
    std::sort(without.begin(), without.end());
    std::sort(with.begin(), with.end());
    const double a = Percentile(without, 0.5), b = Percentile(with, 0.5);
    out["framesets_per_s_without_stream"] = a;
    out["framesets_per_s_with_stream"] = b;
    out["throughput_ratio_with_to_without"] = a > 0 ? b / a : 0.0;
    out["throughput_published"] = st.published;
    out["throughput_dropped"] = st.dropped;
    uint64_t received = 0;
    for (const nlohmann::json& j : summaries) received += j.value("frame_sets_received", 0);
    out["throughput_received_by_all_subscribers"] = received;
  }

  // Latency at a steady 1,000 frame sets/s: the tracker's outputs replayed on schedule.
  {
    std::unique_ptr<LiveStream> stream;
    Result<Subscribers> subs = StartStreamAndSubscribers(o, dir, "latency", &stream);
    if (!subs.ok()) return {{"error", subs.status().message()}};
    const int n = o.quick ? 500 : 3000;
    const int64_t period_ns = 1'000'000;
    const int64_t start = MonotonicNs();
    for (int k = 0; k < n; ++k) {
      const int64_t due = start + k * period_ns;
      while (MonotonicNs() < due) {
        const int64_t left = due - MonotonicNs();
        if (left > 200'000) std::this_thread::sleep_for(std::chrono::nanoseconds(left - 100'000));
      }
      StreamFrameData f = outputs[k % frames];
      f.frame = k;
      stream->Publish(std::move(f));
    }
    const LiveStreamStats st = stream->Close();
    std::vector<nlohmann::json> summaries = Summaries(&*subs);
    double p50 = 0, p99 = 0, worst = 0;
    int64_t missed = 0, received = 0;
    for (const nlohmann::json& j : summaries) {
      p50 = std::max(p50, j.value("latency_p50_ms", 0.0));
      p99 = std::max(p99, j.value("latency_p99_ms", 0.0));
      worst = std::max(worst, j.value("latency_max_ms", 0.0));
      missed += j.value("frame_sets_missed", int64_t{0});
      received += j.value("frame_sets_received", int64_t{0});
    }
    out["latency_rate_per_s"] = 1000;
    out["latency_frame_sets"] = n;
    out["latency_published"] = st.published;
    out["latency_subscribers_reporting"] = summaries.size();
    out["latency_received_by_all_subscribers"] = received;
    out["latency_missed_by_all_subscribers"] = missed;
    // The worst subscriber's percentiles.
    out["latency_p50_ms"] = p50;
    out["latency_p99_ms"] = p99;
    out["latency_max_ms"] = worst;
  }
  std::error_code ec;
  fs::remove_all(dir, ec);
  return out;
}

}  // namespace ocelli
