#include "ocelli/io/body_files.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "ocelli/util/atomic_file.h"

namespace ocelli {
Result<std::unique_ptr<BodyFileWriter>> BodyFileWriter::Open(const std::string& path) {
  std::unique_ptr<BodyFileWriter> w(new BodyFileWriter(path));
  w->fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_APPEND | O_CLOEXEC, 0644);
  if (w->fd_ < 0)
    return Status::IoError(path + ": cannot be opened for writing: " + std::strerror(errno));
  const std::string header = BodiesCsvHeader() + "\n";
  if (int e = WriteAllToFd(w->fd_, header); e != 0) {
    w->Remove();
    return Status::IoError(path + ": write failed: " + std::strerror(e));
  }
  w->good_bytes_ = static_cast<int64_t>(header.size());
  return w;
}

BodyFileWriter::~BodyFileWriter() {
  if (fd_ >= 0) ::close(fd_);
}

void BodyFileWriter::Append(const std::vector<BodyRow>& rows) {
  if (rows.empty()) return;
  std::lock_guard<std::mutex> lock(pending_mutex_);
  pending_.insert(pending_.end(), rows.begin(), rows.end());
}

Status BodyFileWriter::Flush() {
  std::lock_guard<std::mutex> io(io_mutex_);
  std::vector<BodyRow> batch;
  {
    std::lock_guard<std::mutex> lock(pending_mutex_);
    batch.swap(pending_);
  }
  if (!error_.ok() || fd_ < 0 || batch.empty()) return error_;
  std::string text;
  for (const BodyRow& r : batch) text += BodyCsvLine(r) + "\n";
  if (int e = WriteAllToFd(fd_, text); e != 0) {
    const bool cut = ::ftruncate(fd_, good_bytes_) == 0;
    error_ = Status::IoError(
        path_ + ": write failed (" + std::strerror(e) + "); " +
        (cut ? "it holds the bodies up to frame " + std::to_string(flushed_last_frame_)
             : std::string("its last line may be cut")));
    return error_;
  }
  good_bytes_ += static_cast<int64_t>(text.size());
  flushed_rows_ += static_cast<int64_t>(batch.size());
  flushed_last_frame_ = batch.back().frame;
  return Status::Ok();
}

Status BodyFileWriter::Close() {
  Status s = Flush();
  std::lock_guard<std::mutex> io(io_mutex_);
  if (fd_ >= 0) {
    if (::close(fd_) != 0 && s.ok())
      s = Status::IoError(path_ + ": close failed: " + std::strerror(errno));
    fd_ = -1;
  }
  if (!s.ok() && error_.ok()) error_ = s;
  return error_;
}

void BodyFileWriter::Remove() {
  std::lock_guard<std::mutex> io(io_mutex_);
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  std::error_code ec;
  std::filesystem::remove(path_, ec);
}

int64_t BodyFileWriter::flushed_rows() const {
  std::lock_guard<std::mutex> io(io_mutex_);
  return flushed_rows_;
}

}  // namespace ocelli
