#include "ocelli/server/recorder.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <filesystem>
#include <fstream>

#include "ocelli/util/time.h"

namespace ocelli {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

bool ValidName(const std::string& name) {
  if (name.empty() || name.size() > 64) return false;
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '-' || c == '_';
    if (!ok) return false;
  }
  return true;
}

}  // namespace

Recorder::Recorder(const RecorderOptions& options) : options_(options) {}

Recorder::~Recorder() {
  // A recording still open at exit is closed and its files written; a failure can only
  // be logged here.
  if (active()) {
    if (Result<json> r = Stop(); !r.ok()) spdlog::warn("recorder: {}", r.status().message());
  }
}

bool Recorder::active() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return !active_.empty();
}

Result<json> Recorder::Start(const std::string& requested) {
  std::string name = requested;
  if (name.empty()) {
    const std::time_t t = std::time(nullptr);
    std::tm tm{};
    localtime_r(&t, &tm);
    char buf[32];
    std::strftime(buf, sizeof buf, "rec-%Y%m%d-%H%M%S", &tm);
    name = buf;
  }
  if (!ValidName(name)) {
    return Status::InvalidArgument("recording name '" + name +
                                   "': use 1-64 letters, digits, '-' or '_'");
  }
  std::unique_lock<std::mutex> lock(mutex_);
  if (!active_.empty()) return Status::Unavailable("recording '" + active_ + "' is active");
  if (entries_.count(name)) return Status::InvalidArgument("recording '" + name + "' exists");
  std::error_code ec;
  fs::create_directories(options_.dir, ec);
  if (ec) return Status::IoError(options_.dir + ": " + ec.message());
  for (const char* ext : {".csv", ".trc", ".c3d"}) {
    const std::string path = options_.dir + "/" + name + ext;
    if (fs::exists(path)) return Status::InvalidArgument(path + " exists");
  }
  TrackFilesOptions files;
  files.dir = options_.dir;
  files.base = name;
  files.formats = {"csv", "trc", "c3d"};
  files.frame_rate_hz = options_.frame_rate_hz;
  Result<std::unique_ptr<TrackFileWriter>> opened = TrackFileWriter::Open(files);
  if (!opened.ok()) return opened.status();
  files_ = std::move(*opened);
  Entry e;
  e.name = name;
  e.started_wall_ns = WallNs();
  entries_[name] = e;
  active_ = name;
  stop_writer_ = false;
  writer_ = std::thread([this, name] { WriterLoop(name); });
  return EntryJson(entries_[name]);
}

void Recorder::Append(const std::vector<TrackRow>& rows) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (active_.empty() || rows.empty()) return;
  files_->Append(rows);
  Entry& e = entries_[active_];
  e.rows += rows.size();
  if (e.first_frame < 0) e.first_frame = rows.front().frame;
  e.last_frame = rows.back().frame;
}

void Recorder::WriterLoop(std::string name) {
  // CSV and C3D are on disk after every pass (a crash of the process loses at most the
  // last interval); a failed write is kept as the recording's error and ends the writing.
  std::unique_lock<std::mutex> lock(mutex_);
  while (true) {
    wake_.wait_for(lock, std::chrono::milliseconds(options_.flush_interval_ms),
                   [&] { return stop_writer_; });
    const bool stopping = stop_writer_;
    lock.unlock();
    const Status s = files_->Flush();
    lock.lock();
    if (!s.ok()) {
      Entry& e = entries_[name];
      if (e.error.empty()) {
        e.error = s.message();
        spdlog::error("recorder: {}", s.message());
      }
    }
    if (stopping) return;
  }
}

Result<json> Recorder::Stop() {
  std::string name;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (active_.empty()) return Status::Unavailable("no recording is active");
    name = active_;
    active_.clear();  // from now on Append drops rows: the files end here
    stop_writer_ = true;
  }
  wake_.notify_all();
  writer_.join();
  // TRC and the final C3D off the lock (Append ignores rows when none is active).
  const Status closed = files_->Close();
  files_.reset();
  std::lock_guard<std::mutex> lock(mutex_);
  Entry& e = entries_[name];
  e.stopped_wall_ns = WallNs();
  // A file that failed is not offered for download; the CSV keeps its whole lines.
  e.formats = {"csv"};
  if (closed.ok()) {
    e.formats = {"csv", "trc", "c3d"};
  } else if (e.error.empty()) {
    e.error = closed.message();
  }
  return EntryJson(e);
}

json Recorder::EntryJson(const Entry& e) const {
  const bool recording = e.stopped_wall_ns == 0;
  const double frames = e.first_frame < 0 ? 0 : double(e.last_frame - e.first_frame + 1);
  json j = {{"name", e.name},
            {"active", recording},
            {"started_wall_ns", e.started_wall_ns},
            {"stopped_wall_ns", e.stopped_wall_ns},
            {"rows", e.rows},
            {"first_frame", e.first_frame},
            {"last_frame", e.last_frame},
            {"duration_s", frames / options_.frame_rate_hz},
            {"formats", recording ? std::vector<std::string>{} : e.formats},
            {"error", e.error}};
  json urls = json::object();
  for (const std::string& f : e.formats)
    if (!recording) urls[f] = "/api/recordings/" + e.name + "." + f;
  j["downloads"] = urls;
  return j;
}

json Recorder::ToJson() const {
  std::lock_guard<std::mutex> lock(mutex_);
  json list = json::array();
  // Newest first.
  std::vector<const Entry*> sorted;
  for (const auto& [name, e] : entries_) sorted.push_back(&e);
  std::sort(sorted.begin(), sorted.end(),
            [](const Entry* a, const Entry* b) { return a->started_wall_ns > b->started_wall_ns; });
  for (const Entry* e : sorted) list.push_back(EntryJson(*e));
  return {{"active", active_.empty() ? json() : json(active_)},
          {"dir", options_.dir},
          {"recordings", list}};
}

Result<DownloadFile> Recorder::File(const std::string& name, const std::string& format) const {
  if (format != "csv" && format != "trc" && format != "c3d") {
    return Status::InvalidArgument("format '" + format + "': csv, trc or c3d");
  }
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = entries_.find(name);
  if (it == entries_.end()) return Status::NotFound("no recording '" + name + "'");
  if (it->second.stopped_wall_ns == 0)
    return Status::Unavailable("recording '" + name + "' is still active: stop it first");
  const std::vector<std::string>& f = it->second.formats;
  if (std::find(f.begin(), f.end(), format) == f.end())
    return Status::NotFound("recording '" + name + "' has no " + format + ": " + it->second.error);
  static const std::map<std::string, std::string> kTypes = {
      {"csv", "text/csv"}, {"trc", "text/plain"}, {"c3d", "application/octet-stream"}};
  return DownloadFile{options_.dir + "/" + name + "." + format, kTypes.at(format),
                      name + "." + format};
}

}  // namespace ocelli
