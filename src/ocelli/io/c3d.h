// C3D (www.c3d.org), the motion-capture exchange format read by Vicon Nexus, Qualisys,
// OpenSim, Mokka, ezc3d, btk... We write the float ("real") form with Intel byte order:
//   block 1      header (frame range, point count, scale -1 = float, frame rate)
//   block 2..    parameters: groups POINT (USED, FRAMES, SCALE, RATE, DATA_START, UNITS,
//                LABELS, DESCRIPTIONS), ANALOG (USED, RATE), MANUFACTURER
//   then         per frame, per point: X, Y, Z (mm, float32) and the residual/camera word
//                (float32: -1 = not seen this frame; else camera-mask << 8 | residual)
// Points are the markers (labels M<id>), in order of first appearance.
// The residual byte holds the marker's reprojection RMS in tenths of a pixel (0..255),
// the camera byte the number of cameras as a mask of that many low bits (C3D has no
// count field; masks are what readers show).
//
// More than 255 markers continue their labels in LABELS2, LABELS3, ...; more than 65535
// frames give 65535 in the header and the count in TRIAL:ACTUAL_END_FIELD.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "ocelli/io/csv_tables.h"
#include "ocelli/util/status.h"

namespace ocelli {

// What one file holds (the parameter section's 255 blocks, and a bound on frames that
// keeps one absurd frame number from filling the disk with empty frames).
constexpr int kC3dMaxPoints = 2048;
constexpr int64_t kC3dMaxFrames = 100'000'000;

// The whole file, atomically (temporary + rename). Frames from the first row's to the
// last's; markers in order of first appearance.
Status WriteC3d(const std::string& path, const std::vector<TrackRow>& rows, double frame_rate_hz);

// A C3D file written as a recording goes, valid after every Append: the data are written
// before the header that counts them, so a process killed at any moment leaves a file
// that reads back up to its last Append. Point slots are reserved ahead (16, doubled
// when full, the file then laid out anew from all rows; spare slots are labelled
// UNUSED<k> and never seen). Finish rewrites it with exactly the markers seen.
class C3dStreamWriter {
 public:
  static Result<std::unique_ptr<C3dStreamWriter>> Create(const std::string& path,
                                                         double frame_rate_hz);
  ~C3dStreamWriter();
  C3dStreamWriter(const C3dStreamWriter&) = delete;
  C3dStreamWriter& operator=(const C3dStreamWriter&) = delete;

  // `rows`: the new rows (any frames); `all_rows`: every row so far, `rows` included
  // (what a new layout is written from). After an error every call returns it.
  Status Append(const std::vector<TrackRow>& rows, const std::vector<TrackRow>& all_rows);
  Status Finish(const std::vector<TrackRow>& all_rows);

 private:
  C3dStreamWriter(std::string path, double frame_rate_hz);
  Status Relayout(const std::vector<TrackRow>& all_rows);
  Status WriteHead();
  size_t HeadBytes() const;

  std::string path_;
  double frame_rate_hz_;
  int fd_ = -1;
  size_t capacity_ = 0;
  std::vector<int64_t> ids_;
  std::map<int64_t, size_t> slot_;
  int64_t first_frame_ = 0;
  int64_t nframes_ = 0;
  off_t data_offset_ = 0;
  Status error_;
};

// Reads what WriteC3d writes (and other float/integer C3D files with Intel byte order):
// the labels, frame rate and per-frame points, back into track rows (frame numbers from
// the file's first frame minus one, so frame 0 is the first).
// A file cut short (more frames in the header than data) is an error naming the frame.
struct C3dContents {
  double frame_rate_hz = 0;
  int first_frame = 1;
  std::vector<std::string> labels;
  std::vector<TrackRow> rows;  // id = index of the label; only points seen (residual >= 0)
};
Result<C3dContents> ReadC3d(const std::string& path);

}  // namespace ocelli
