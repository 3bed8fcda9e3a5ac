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
#pragma once

#include <string>
#include <vector>

#include "ocelli/io/csv_tables.h"
#include "ocelli/util/status.h"

namespace ocelli {

Status WriteC3d(const std::string& path, const std::vector<TrackRow>& rows, double frame_rate_hz);

// Reads what WriteC3d writes (and other float/integer C3D files with Intel byte order):
// the labels, frame rate and per-frame points, back into track rows (frame numbers from
// the file's first frame minus one, so frame 0 is the first).
struct C3dContents {
  double frame_rate_hz = 0;
  int first_frame = 1;
  std::vector<std::string> labels;
  std::vector<TrackRow> rows;  // id = index of the label; only points seen (residual >= 0)
};
Result<C3dContents> ReadC3d(const std::string& path);

}  // namespace ocelli
