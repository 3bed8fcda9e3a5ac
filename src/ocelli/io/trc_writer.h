// TRC (Motion Analysis / OpenSim marker file): tab-separated text, one row per frame,
// X Y Z per marker in mm, empty fields where a marker is not seen.
#pragma once

#include <string>
#include <vector>

#include "ocelli/io/csv_tables.h"
#include "ocelli/util/status.h"

namespace ocelli {

// `rows` as in tracks.csv; markers become columns M<id> in order of first appearance.
// Frames are numbered from 1 in the file (TRC convention), in the order of `frame`.
Status WriteTrc(const std::string& path, const std::vector<TrackRow>& rows, double frame_rate_hz);

}  // namespace ocelli
