// The tracks of a run written as the run goes, so a crash (kill -9, power cut of the
// process) loses at most what came since the last Flush: BASE.csv gets whole lines
// appended, BASE.c3d frames written before the header that counts them (c3d.h); BASE.trc,
// whose header needs the whole run, is written once at Close. Callers flush at least once
// a second (docs/recordings.md).
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "ocelli/io/c3d.h"
#include "ocelli/io/csv_tables.h"
#include "ocelli/util/status.h"

namespace ocelli {

struct TrackFilesOptions {
  std::string dir;                             // created if missing
  std::string base = "tracks";                 // DIR/BASE.csv, .trc, .c3d
  std::vector<std::string> formats = {"csv"};  // csv, trc, c3d
  double frame_rate_hz = 30;                   // written into TRC and C3D
};

class TrackFileWriter {
 public:
  // Creates (truncates) the files of the streamed formats; errors name the file.
  static Result<std::unique_ptr<TrackFileWriter>> Open(const TrackFilesOptions& options);
  ~TrackFileWriter();
  TrackFileWriter(const TrackFileWriter&) = delete;
  TrackFileWriter& operator=(const TrackFileWriter&) = delete;

  // Any thread; only queues the rows.
  void Append(const std::vector<TrackRow>& rows);
  // The queued rows onto disk. A failed write leaves each file as it was after the last
  // good Flush (a CSV is cut back to its last whole line) and the error is returned by
  // every later call.
  Status Flush();
  // Flush, then TRC and the final C3D (atomically). Idempotent. `final_rows` (the same
  // rows with what only the whole run gives, the smoothed estimates): tracks.csv is
  // rewritten with them (atomically: the streamed file stays until the new one is whole)
  // and TRC and C3D are made from them.
  Status Close(const std::vector<TrackRow>* final_rows = nullptr);
  // A failed run: deletes every file this writer made (and its folder if it made it and
  // nothing else is in it).
  void Remove();

  // Rows on disk and the last frame among them (-1: none yet).
  int64_t flushed_rows() const;
  int64_t flushed_last_frame() const;
  // Every row appended and flushed (after Close: the whole run).
  std::vector<TrackRow> rows() const;
  std::vector<std::string> paths() const;  // the files of the asked formats

 private:
  explicit TrackFileWriter(const TrackFilesOptions& options);
  bool Wants(const std::string& format) const;
  std::string PathOf(const std::string& ext) const;

  TrackFilesOptions options_;
  mutable std::mutex pending_mutex_;
  std::vector<TrackRow> pending_;
  mutable std::mutex io_mutex_;  // everything below
  std::vector<TrackRow> all_;
  int csv_fd_ = -1;
  int64_t csv_good_bytes_ = 0;
  std::unique_ptr<C3dStreamWriter> c3d_;
  int64_t flushed_rows_ = 0;
  int64_t flushed_last_frame_ = -1;
  Status error_;
  bool closed_ = false;
  bool created_dir_ = false;
};

}  // namespace ocelli
