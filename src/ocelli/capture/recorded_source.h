// A recorded source named as on the command line and in node configs: "dir:DIR" (image
// folders, dir_source.h) or "video:DIR" (one video per camera, video_source.h).
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "ocelli/capture/frame_source.h"

namespace ocelli {

struct RecordedSource {
  std::unique_ptr<FrameSource> source;
  std::string folder;  // DIR (its rig.yaml and truth.csv are the defaults)
  double fps = 0;      // the frame rate scene times are counted in
};

bool IsRecordedSourceSpec(std::string_view spec);

// fps > 0 overrides (images: else 30; videos: else the files' rate); `cameras` empty =
// every camera found. Errors name the folder or file.
Result<RecordedSource> OpenRecordedSource(const std::string& spec, double fps,
                                          const std::vector<CameraId>& cameras = {});

}  // namespace ocelli
