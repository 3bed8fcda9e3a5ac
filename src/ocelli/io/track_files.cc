#include "ocelli/io/track_files.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>

#include "ocelli/io/trc_writer.h"
#include "ocelli/util/atomic_file.h"

namespace ocelli {

namespace fs = std::filesystem;

TrackFileWriter::TrackFileWriter(const TrackFilesOptions& options) : options_(options) {}

TrackFileWriter::~TrackFileWriter() {
  if (csv_fd_ >= 0) ::close(csv_fd_);
}

bool TrackFileWriter::Wants(const std::string& format) const {
  return std::find(options_.formats.begin(), options_.formats.end(), format) !=
         options_.formats.end();
}

std::string TrackFileWriter::PathOf(const std::string& ext) const {
  return (fs::path(options_.dir) / (options_.base + "." + ext)).string();
}

std::vector<std::string> TrackFileWriter::paths() const {
  std::vector<std::string> p;
  for (const char* f : {"csv", "trc", "c3d"})
    if (Wants(f)) p.push_back(PathOf(f));
  return p;
}

Result<std::unique_ptr<TrackFileWriter>> TrackFileWriter::Open(const TrackFilesOptions& options) {
  for (const std::string& f : options.formats) {
    if (f != "csv" && f != "trc" && f != "c3d")
      return Status::InvalidArgument("unknown output format '" + f + "' (csv, trc, c3d)");
  }
  if (!(options.frame_rate_hz > 0) || !std::isfinite(options.frame_rate_hz))
    return Status::InvalidArgument("frame rate must be a positive number");
  std::error_code ec;
  const bool existed = fs::exists(options.dir, ec);
  fs::create_directories(options.dir, ec);
  if (ec) return Status::IoError(options.dir + ": cannot create folder: " + ec.message());
  std::unique_ptr<TrackFileWriter> w(new TrackFileWriter(options));
  w->created_dir_ = !existed;
  // Formats written only at Close (TRC) would find a read-only folder only then.
  if (::access(options.dir.c_str(), W_OK) != 0) {
    w->Remove();
    return Status::IoError(options.dir + ": folder is not writable");
  }
  if (w->Wants("csv")) {
    const std::string path = w->PathOf("csv");
    w->csv_fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_APPEND | O_CLOEXEC, 0644);
    if (w->csv_fd_ < 0)
      return Status::IoError(path + ": cannot be opened for writing: " + std::strerror(errno));
    const std::string header = TracksCsvHeader() + "\n";
    if (int e = WriteAllToFd(w->csv_fd_, header); e != 0) {
      w->Remove();
      return Status::IoError(path + ": write failed: " + std::strerror(e));
    }
    w->csv_good_bytes_ = static_cast<int64_t>(header.size());
  }
  if (w->Wants("c3d")) {
    Result<std::unique_ptr<C3dStreamWriter>> c =
        C3dStreamWriter::Create(w->PathOf("c3d"), options.frame_rate_hz);
    if (!c.ok()) {
      w->Remove();
      return c.status();
    }
    w->c3d_ = std::move(*c);
  }
  // A TRC of an earlier run would look like this run's until Close replaces it.
  if (w->Wants("trc")) fs::remove(w->PathOf("trc"), ec);
  return w;
}

void TrackFileWriter::Append(const std::vector<TrackRow>& rows) {
  if (rows.empty()) return;
  std::lock_guard<std::mutex> lock(pending_mutex_);
  pending_.insert(pending_.end(), rows.begin(), rows.end());
}

Status TrackFileWriter::Flush() {
  std::lock_guard<std::mutex> io(io_mutex_);
  std::vector<TrackRow> batch;
  {
    std::lock_guard<std::mutex> lock(pending_mutex_);
    batch.swap(pending_);
  }
  if (!error_.ok() || closed_) {
    all_.insert(all_.end(), batch.begin(), batch.end());
    return error_;
  }
  if (batch.empty()) return Status::Ok();
  all_.insert(all_.end(), batch.begin(), batch.end());
  if (csv_fd_ >= 0) {
    std::string text;
    for (const TrackRow& r : batch) text += TrackCsvLine(r) + "\n";
    if (int e = WriteAllToFd(csv_fd_, text); e != 0) {
      // Back to the last whole line, so the file reads as the run up to the last Flush.
      const bool cut = ::ftruncate(csv_fd_, csv_good_bytes_) == 0;
      error_ = Status::IoError(
          PathOf("csv") + ": write failed (" + std::strerror(e) + "); " +
          (cut ? "it holds the tracks up to frame " + std::to_string(flushed_last_frame_)
               : std::string("its last line may be cut")));
      return error_;
    }
    csv_good_bytes_ += static_cast<int64_t>(text.size());
  }
  if (c3d_) {
    if (Status s = c3d_->Append(batch, all_); !s.ok()) {
      error_ = s;
      return error_;
    }
  }
  flushed_rows_ += static_cast<int64_t>(batch.size());
  for (const TrackRow& r : batch) flushed_last_frame_ = std::max(flushed_last_frame_, r.frame);
  return Status::Ok();
}

Status TrackFileWriter::Close(const std::vector<TrackRow>* final_rows) {
  if (Status s = Flush(); !s.ok()) return s;
  std::lock_guard<std::mutex> io(io_mutex_);
  if (closed_) return error_;
  closed_ = true;
  if (csv_fd_ >= 0) {
    const int rc = ::close(csv_fd_);
    csv_fd_ = -1;
    if (rc != 0)
      error_ = Status::IoError(PathOf("csv") + ": close failed: " + std::strerror(errno));
  }
  if (final_rows && error_.ok()) {
    if (final_rows->size() != all_.size()) {
      error_ = Status::Internal(PathOf("csv") + ": the final rows are not the streamed ones");
    } else {
      all_ = *final_rows;
      if (Wants("csv")) error_ = WriteTracksCsv(PathOf("csv"), all_);
    }
  }
  if (error_.ok() && Wants("trc")) error_ = WriteTrc(PathOf("trc"), all_, options_.frame_rate_hz);
  if (error_.ok() && c3d_) error_ = c3d_->Finish(all_);
  c3d_.reset();
  return error_;
}

void TrackFileWriter::Remove() {
  std::lock_guard<std::mutex> io(io_mutex_);
  if (csv_fd_ >= 0) ::close(csv_fd_);
  csv_fd_ = -1;
  c3d_.reset();
  std::error_code ec;
  for (const char* f : {"csv", "trc", "c3d"})
    if (Wants(f)) fs::remove(PathOf(f), ec);
  // A folder this writer made goes too if nothing else is in it.
  if (created_dir_ && fs::is_empty(options_.dir, ec)) fs::remove(options_.dir, ec);
  closed_ = true;
}

int64_t TrackFileWriter::flushed_rows() const {
  std::lock_guard<std::mutex> io(io_mutex_);
  return flushed_rows_;
}

int64_t TrackFileWriter::flushed_last_frame() const {
  std::lock_guard<std::mutex> io(io_mutex_);
  return flushed_last_frame_;
}

std::vector<TrackRow> TrackFileWriter::rows() const {
  std::lock_guard<std::mutex> io(io_mutex_);
  return all_;
}

}  // namespace ocelli
