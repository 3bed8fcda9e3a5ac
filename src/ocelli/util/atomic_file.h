// Writing a file so that readers never see half of it and a failed write never leaves
// a partial or stale-looking file: the content goes to a temporary file beside the
// target, which is renamed over it only once it is complete (rename is atomic within a
// file system). A full disk, a vanished folder or a writer's error all end in an error
// Status with the target path, and the temporary file removed.
#pragma once

#include <functional>
#include <string>

#include "ocelli/util/status.h"

namespace ocelli {

// `write` writes the whole content to the path it is given (a temporary file); its
// error, if any, is returned as it is.
Status WriteFileAtomically(const std::string& path,
                           const std::function<Status(const std::string& tmp_path)>& write);
// The same for a text in memory.
Status WriteTextFileAtomically(const std::string& path, const std::string& text);

// All of `text` written to `fd` (retrying short writes and EINTR), or the errno of the
// failure (ENOSPC for a write that makes no progress); 0 on success.
int WriteAllToFd(int fd, const std::string& text);

}  // namespace ocelli
