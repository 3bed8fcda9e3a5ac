// Frames from video files, one per camera: DIR/cam<k>.avi (or .mp4, .mkv, .mov, .mjpg;
// whatever codec the installed OpenCV reads), frame k of every file being trigger k.
// Frames are converted to 8-bit grey. Scene time comes from DIR/truth.csv where present,
// else frame / fps (the files' own frame rate unless options.fps > 0). A camera whose
// file cannot give frame k (it ends, or a frame is damaged) reports a non-ok status for
// that trigger; the others go on.
#pragma once

#include <map>
#include <memory>
#include <opencv2/videoio.hpp>
#include <string>
#include <vector>

#include "ocelli/capture/frame_source.h"

namespace ocelli {

struct VideoSourceOptions {
  double fps = 0;                 // > 0: overrides the files' frame rate
  std::vector<CameraId> cameras;  // subset to read; empty = all found
};

class VideoSource : public FrameSource {
 public:
  // Fails (naming the file) if DIR has no cam<k> video or one cannot be opened.
  static Result<std::unique_ptr<VideoSource>> Open(const std::string& dir,
                                                   const VideoSourceOptions& options);

  std::vector<CameraId> cameras() const override { return cameras_; }
  // The shortest file's frame count (as the container reports it).
  int64_t num_frames() const override { return num_frames_; }
  // Sequential reads; a jump to another frame seeks (exact for intra-only codecs such
  // as MJPEG, the container's best effort otherwise).
  std::vector<CapturedFrame> Capture(int64_t sequence) override;
  std::string description() const override { return "video:" + dir_; }
  double fps() const { return fps_; }

 private:
  struct Video {
    CameraId id;
    std::string path;
    cv::VideoCapture capture;
    int64_t next_frame = 0;
  };
  VideoSource() = default;
  std::string dir_;
  std::vector<CameraId> cameras_;
  std::vector<Video> videos_;
  int64_t num_frames_ = 0;
  double fps_ = 30;
  std::map<int64_t, double> time_of_frame_;
};

}  // namespace ocelli
