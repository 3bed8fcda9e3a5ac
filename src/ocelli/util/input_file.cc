#include "ocelli/util/input_file.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

namespace ocelli {

Status CheckInputFile(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    if (errno == ENOENT || errno == ENOTDIR) return Status::NotFound(path + ": no such file");
    return Status::InvalidArgument(path + ": " + std::strerror(errno));
  }
  if (S_ISREG(st.st_mode)) return Status::Ok();
  if (S_ISDIR(st.st_mode)) return Status::InvalidArgument(path + ": is a folder, not a file");
  const char* what = S_ISFIFO(st.st_mode)   ? "a FIFO"
                     : S_ISSOCK(st.st_mode) ? "a socket"
                                            : "a device";
  return Status::InvalidArgument(path + ": is " + std::string(what) + ", not a regular file");
}

Status CheckOutputFolder(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::path p = fs::absolute(dir.empty() ? "." : dir, ec);
  if (fs::exists(p, ec) && !fs::is_directory(p, ec))
    return Status::InvalidArgument(dir + ": is a file, not a folder");
  while (!fs::exists(p, ec) && p.has_parent_path() && p != p.parent_path()) p = p.parent_path();
  if (!fs::is_directory(p, ec))
    return Status::InvalidArgument(dir + ": cannot be made (" + p.string() + " is a file)");
  if (::access(p.c_str(), W_OK) != 0)
    return Status::InvalidArgument(dir + ": " + p.string() + " is not writable");
  return Status::Ok();
}

}  // namespace ocelli
