// The calibration board to print: the papers' chessboard with its orientation mark (or
// any ChessboardSpec) drawn at true scale with cairo, as PDF, SVG or PNG (at a given
// resolution, for checking a print against the detector). What is drawn is what
// scene/chessboard.h defines and the detector expects: black squares where (row + col)
// is even, the white disc in square (mark_row, mark_col), the white margin around.
#pragma once

#include <string>

#include "ocelli/scene/chessboard.h"
#include "ocelli/util/status.h"

namespace ocelli {

struct BoardPrintOptions {
  // The page: "a4" (210 x 297 mm), "letter" (215.9 x 279.4 mm), or "fit" (the board and
  // its margin exactly). A board larger than the page is refused (print it on a larger
  // page, or use "fit" and a plotter).
  std::string page = "a4";
  double png_dpi = 300;  // PNG only
  // Two caption lines under the board (its size and the check to make on the print),
  // the letters this many mm high; 0: none.
  double caption_mm = 3;
};

// The format comes from the extension: .pdf, .svg or .png. Written to a temporary file
// and renamed, so a failed write leaves no partial board.
Status WriteBoardPrint(const ChessboardSpec& board, const std::string& path,
                       const BoardPrintOptions& options = {});

}  // namespace ocelli
