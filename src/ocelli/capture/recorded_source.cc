#include "ocelli/capture/recorded_source.h"

#include "ocelli/capture/dir_source.h"
#include "ocelli/capture/video_source.h"

namespace ocelli {

bool IsRecordedSourceSpec(std::string_view spec) {
  return spec.substr(0, 4) == "dir:" || spec.substr(0, 6) == "video:";
}

Result<RecordedSource> OpenRecordedSource(const std::string& spec, double fps,
                                          const std::vector<CameraId>& cameras) {
  RecordedSource r;
  if (spec.rfind("video:", 0) == 0) {
    r.folder = spec.substr(6);
    VideoSourceOptions o;
    if (fps > 0) o.fps = fps;
    o.cameras = cameras;
    auto v = VideoSource::Open(r.folder, o);
    if (!v.ok()) return v.status();
    r.fps = (*v)->fps();
    r.source = std::move(*v);
  } else if (spec.rfind("dir:", 0) == 0) {
    r.folder = spec.substr(4);
    DirSourceOptions o;
    if (fps > 0) o.fps = fps;
    o.cameras = cameras;
    auto d = DirSource::Open(r.folder, o);
    if (!d.ok()) return d.status();
    r.fps = o.fps;
    r.source = std::move(*d);
  } else {
    return Status::InvalidArgument("'" + spec + "' is neither dir:DIR nor video:DIR");
  }
  return r;
}

}  // namespace ocelli
