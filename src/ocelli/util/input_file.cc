#include "ocelli/util/input_file.h"

#include <sys/stat.h>

#include <cerrno>
#include <cstring>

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

}  // namespace ocelli
