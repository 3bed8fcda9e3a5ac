// The frame folder: the one on-disk layout of recorded frame sets. `ocelli sim` and
// `ocelli cameras grab` write it; `ocelli track --source dir:`, `ocelli detect` and
// `ocelli calibrate rig` read it (docs/file-formats.md):
//
//   DIR/cam<k>/<frame>.<ext>   one 8-bit grey image per camera k and frame; frame a
//                              decimal number (written %06d), ext one of
//                              png pgm tif tiff bmp jpg jpeg (any case); written as png
//   DIR/rig.yaml               the rig, optional
//   DIR/truth.csv              the simulator's truth, optional (frame times from it)
//
// Every reader goes through IndexFrameFolder, so they agree on what is a frame.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "ocelli/util/status.h"

namespace ocelli {

// "cam<k>", the folder of camera k.
std::string CameraFolderName(int64_t camera);
// DIR/cam<k>/<frame:06d>.<ext>, the path a writer uses.
std::string FrameImagePath(const std::string& dir, int64_t camera, int64_t frame,
                           const std::string& ext = "png");
// True for the image file endings of the layout (".png", ".JPG", ...).
bool IsFrameImageExtension(const std::string& extension);

struct FrameFolderIndex {
  std::string dir;
  std::vector<int64_t> cameras;  // ids of the cam<k> folders that hold a frame, sorted
  // frame -> camera -> image path; a camera without an image for a frame is absent.
  std::map<int64_t, std::map<int64_t, std::string>> images;
  // Image files whose name is not a frame number, and a frame given twice in one camera
  // folder (000001.png and 000001.jpg), one line each naming the file.
  std::vector<std::string> problems;

  int64_t num_frames() const { return images.empty() ? 0 : images.rbegin()->first + 1; }
  // The image of camera k in frame f, or "" if none.
  std::string Find(int64_t camera, int64_t frame) const;
};

struct FrameFolderOptions {
  // Only these cameras (empty: all cam<k> folders).
  std::vector<int64_t> cameras;
  // Frame numbers above this are refused (a stray 999999999.png would otherwise make a
  // reader walk a billion empty frames).
  int64_t max_frame = 10'000'000;
};

// Lists DIR's frames. NotFound if DIR is not a folder or holds no cam<k>/<frame> image;
// InvalidArgument for a frame number above options.max_frame (naming the file).
Result<FrameFolderIndex> IndexFrameFolder(const std::string& dir,
                                          const FrameFolderOptions& options = {});

}  // namespace ocelli
