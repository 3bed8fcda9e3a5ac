// Recordings of the 3-D tracks made from the control app: while one is active, every
// processed frame set's markers go to NAME.csv (the tracks.csv format of
// docs/file-formats.md) and NAME.c3d, put on disk by a writer thread every
// flush_interval_ms (io/track_files.h: a crash loses at most that), so the tracker only
// hands rows over under a short lock; at stop, NAME.trc and the final NAME.c3d.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "ocelli/io/csv_tables.h"
#include "ocelli/io/track_files.h"
#include "ocelli/server/control_backend.h"
#include "ocelli/util/status.h"

namespace ocelli {

struct RecorderOptions {
  std::string dir;              // where NAME.csv, .trc, .c3d go (created if missing)
  double frame_rate_hz = 30;    // of the frame sets (TRC and C3D need it)
  int flush_interval_ms = 100;  // how often the writer thread appends to the CSV
};

class Recorder {
 public:
  explicit Recorder(const RecorderOptions& options);
  ~Recorder();  // stops an active recording (its files are complete)
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  // name: letters, digits, '-', '_' (1-64); empty: rec-<date>-<time>. Errors: one is
  // active already (Unavailable), a bad or used name (InvalidArgument), the disk.
  Result<nlohmann::json> Start(const std::string& name);
  Result<nlohmann::json> Stop();  // Unavailable when none is active
  // The tracker's thread: the rows of one frame set (nothing happens unless active).
  void Append(const std::vector<TrackRow>& rows);
  bool active() const;
  nlohmann::json ToJson() const;  // {"active": name or null, "recordings": [...]}
  Result<DownloadFile> File(const std::string& name, const std::string& format) const;

 private:
  struct Entry {
    std::string name;
    int64_t started_wall_ns = 0;
    int64_t stopped_wall_ns = 0;
    uint64_t rows = 0;
    int64_t first_frame = -1, last_frame = -1;
    std::vector<std::string> formats;  // files ready to download
    std::string error;                 // of writing, if any
  };
  void WriterLoop(std::string name);
  nlohmann::json EntryJson(const Entry& e) const;

  RecorderOptions options_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::map<std::string, Entry> entries_;
  std::string active_;                      // name, empty when none
  std::unique_ptr<TrackFileWriter> files_;  // of the active recording
  bool stop_writer_ = false;
  std::thread writer_;
};

}  // namespace ocelli
