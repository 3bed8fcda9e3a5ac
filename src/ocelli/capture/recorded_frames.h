// What the recorded-frame sources (dir_source.h, video_source.h) share: scene times from
// a recording's truth.csv, and turning a decoded image into the 8-bit grey the pipeline
// takes.
#pragma once

#include <cstdint>
#include <map>
#include <opencv2/core.hpp>
#include <string>

#include "ocelli/util/status.h"

namespace ocelli {

// frame -> time_s from DIR/truth.csv; empty if the folder has none. Errors name file:line.
Result<std::map<int64_t, double>> ReadFrameTimes(const std::string& dir);

// Colour (BGR, BGRA) to grey, 16-bit to 8-bit (top byte). Not ok, naming `what`, for any
// other format; the image is then left as it was.
Status ToGrey8(cv::Mat* image, const std::string& what);

}  // namespace ocelli
