#include "ocelli/util/atomic_file.h"

#include <unistd.h>

#include <cerrno>
#include <filesystem>
#include <fstream>

namespace ocelli {

namespace fs = std::filesystem;

Status WriteFileAtomically(const std::string& path,
                           const std::function<Status(const std::string& tmp_path)>& write) {
  // Same folder (so rename stays within one file system), same extension (writers such
  // as OpenCV's FileStorage choose the format from it), unique per process.
  const fs::path target(path);
  const fs::path tmp =
      target.parent_path() / ("." + target.stem().string() + ".tmp" + std::to_string(::getpid()) +
                              target.extension().string());
  std::error_code ec;
  Status s = write(tmp.string());
  if (s.ok() && !fs::is_regular_file(tmp, ec)) {
    s = Status::IoError(path + ": nothing was written");
  }
  if (!s.ok()) {
    fs::remove(tmp, ec);
    return s;
  }
  fs::rename(tmp, target, ec);
  if (ec) {
    fs::remove(tmp, ec);
    return Status::IoError(path + ": cannot be written (" + ec.message() + ")");
  }
  return Status::Ok();
}

Status WriteTextFileAtomically(const std::string& path, const std::string& text) {
  return WriteFileAtomically(path, [&](const std::string& tmp) {
    std::ofstream out(tmp, std::ios::trunc | std::ios::binary);
    if (!out) return Status::IoError(path + ": cannot be opened for writing");
    out << text;
    out.flush();
    if (!out) return Status::IoError(path + ": write failed (disk full?)");
    out.close();
    if (!out) return Status::IoError(path + ": write failed on close (disk full?)");
    return Status::Ok();
  });
}

int WriteAllToFd(int fd, const std::string& text) {
  const char* p = text.data();
  size_t n = text.size();
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0 && errno == EINTR) continue;
    if (w < 0) return errno;
    if (w == 0) return ENOSPC;
    p += w;
    n -= static_cast<size_t>(w);
  }
  return 0;
}

}  // namespace ocelli
