// `ocelli board --out board.pdf|svg|png`: the calibration board to print, at true scale
// (calib/board_print.h).
#include <iostream>

#include "ocelli/calib/board_print.h"
#include "ocelli/exe/command.h"

namespace ocelli {
namespace {

std::function<int()> SetupBoard(CLI::App* app) {
  struct Args {
    std::string out, page = "a4";
    int squares_x = 8, squares_y = 8;
    double square_mm = 20, mark_radius_mm = 4, margin_mm = 20, dpi = 300;
    bool no_mark = false;
  };
  auto a = std::make_shared<Args>();
  app->add_option("--out", a->out, "board.pdf, board.svg or board.png")->required();
  app->add_option("--squares-x", a->squares_x, "squares along a row")->capture_default_str();
  app->add_option("--squares-y", a->squares_y, "squares along a column")->capture_default_str();
  app->add_option("--square-mm", a->square_mm, "side of a square, mm")->capture_default_str();
  app->add_option("--margin-mm", a->margin_mm, "white margin around the squares, mm")
      ->capture_default_str();
  app->add_option("--mark-radius-mm", a->mark_radius_mm, "radius of the orientation mark, mm")
      ->capture_default_str();
  app->add_flag("--no-mark", a->no_mark, "no orientation mark (calibrate with --no-mark)");
  app->add_option("--page", a->page, "a4 | letter | fit (the board's own size)")
      ->capture_default_str();
  app->add_option("--dpi", a->dpi, "resolution of a PNG")->capture_default_str();
  return [=]() {
    ChessboardSpec b;
    b.squares_x = a->squares_x;
    b.squares_y = a->squares_y;
    b.square_mm = a->square_mm;
    b.margin_mm = a->margin_mm;
    b.mark_radius_mm = a->mark_radius_mm;
    b.has_mark = !a->no_mark;
    BoardPrintOptions o;
    o.page = a->page;
    o.png_dpi = a->dpi;
    if (Status s = WriteBoardPrint(b, a->out, o); !s.ok()) {
      std::cerr << "ocelli board: " << s.message() << "\n";
      return s.code() == StatusCode::kInvalidArgument ? kExitBadInput : kExitFailure;
    }
    std::cout << "wrote " << a->out << ": " << b.squares_x << " x " << b.squares_y << " squares of "
              << b.square_mm << " mm" << (b.has_mark ? " with the mark" : "")
              << ". Print at 100 % (no fit-to-page) and check that a row of " << b.squares_x
              << " squares measures " << b.squares_x * b.square_mm << " mm.\n";
    return kExitOk;
  };
}

OCELLI_REGISTER_COMMAND("board", "the calibration board to print (PDF, SVG, PNG)", SetupBoard);

}  // namespace
}  // namespace ocelli
