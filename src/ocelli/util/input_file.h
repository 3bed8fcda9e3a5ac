// Before a file a user named is opened: a FIFO would block the open (and the run) until
// someone writes to it, a folder opens as an empty stream on some systems, a device can
// be endless. Only regular files are read as inputs.
#pragma once

#include <string>

#include "ocelli/util/status.h"

namespace ocelli {

// NotFound when there is nothing at `path`; InvalidArgument, naming the path and what it
// is, when it is a folder, a FIFO, a socket or a device.
Status CheckInputFile(const std::string& path);

// Before a run's work: the folder an output goes to (`dir`, made later if missing) can be
// made and written. InvalidArgument naming `dir`: it is a file, or the nearest folder
// that exists is not writable.
Status CheckOutputFolder(const std::string& dir);

}  // namespace ocelli
