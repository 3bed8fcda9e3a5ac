// Frames from a frame folder as written by `ocelli sim` or `ocelli cameras grab`
// (io/frame_folder.h: DIR/cam<k>/<frame>.<png|jpg|...>; colour images are converted to
// grey). Camera ids are the <k> of the folder names. Scene time comes from DIR/truth.csv where
// present (its time_s per frame), else frame / fps.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "ocelli/capture/frame_source.h"
#include "ocelli/io/frame_folder.h"

namespace ocelli {

struct DirSourceOptions {
  double fps = 30.0;              // used when there is no truth.csv
  std::vector<CameraId> cameras;  // subset to read; empty = all found
};

class DirSource : public FrameSource {
 public:
  // Fails if DIR has no cam<k> folder with frames.
  static Result<std::unique_ptr<DirSource>> Open(const std::string& dir,
                                                 const DirSourceOptions& options);

  std::vector<CameraId> cameras() const override { return cameras_; }
  int64_t num_frames() const override { return num_frames_; }
  std::vector<CapturedFrame> Capture(int64_t sequence) override;
  std::string description() const override { return "dir:" + dir_; }

 private:
  DirSource() = default;
  std::string dir_;
  DirSourceOptions options_;
  std::vector<CameraId> cameras_;
  FrameFolderIndex index_;
  int64_t num_frames_ = 0;
  std::map<int64_t, double> time_of_frame_;
};

}  // namespace ocelli
