// bodies.csv written as the run goes, with the crash and full-disk safety of the tracks
// (track_files.h): whole lines appended at each Flush, a failed write cut back to the
// last whole line and returned by every later call; docs/recordings.md.
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "ocelli/io/csv_tables.h"
#include "ocelli/util/status.h"

namespace ocelli {

class BodyFileWriter {
 public:
  // Creates (truncates) `path` and writes the header; the folder must exist.
  static Result<std::unique_ptr<BodyFileWriter>> Open(const std::string& path);
  ~BodyFileWriter();
  BodyFileWriter(const BodyFileWriter&) = delete;
  BodyFileWriter& operator=(const BodyFileWriter&) = delete;

  // Any thread; only queues the rows.
  void Append(const std::vector<BodyRow>& rows);
  // The queued rows onto disk.
  Status Flush();
  // Flush and close. Idempotent.
  Status Close();
  // A failed run: deletes the file.
  void Remove();

  int64_t flushed_rows() const;
  const std::string& path() const { return path_; }

 private:
  explicit BodyFileWriter(std::string path) : path_(std::move(path)) {}

  std::string path_;
  std::mutex pending_mutex_;
  std::vector<BodyRow> pending_;
  mutable std::mutex io_mutex_;
  int fd_ = -1;
  int64_t good_bytes_ = 0;
  int64_t flushed_rows_ = 0;
  int64_t flushed_last_frame_ = -1;
  Status error_;
};

}  // namespace ocelli
