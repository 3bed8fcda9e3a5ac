#include "ocelli/calib/board_print.h"

#include <cairo-pdf.h>
#include <cairo-svg.h>
#include <cairo.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "ocelli/util/atomic_file.h"

namespace ocelli {
namespace {

constexpr double kPtPerMm = 72.0 / 25.4;
constexpr double kMmPerInch = 25.4;
// Page edge to board: printers do not print the last few millimetres.
constexpr double kPrinterMarginMm = 5.0;

struct Page {
  double width_mm = 0, height_mm = 0;
};

struct DrawOptions : BoardPrintOptions {
  bool page_fit = false;  // the board at the page's top, the caption below it
};

// Draws the board on `cr`, whose unit is 1 mm with y down, the board's outer rectangle
// (squares and margin) with its top-left corner at (x0, y0). The board frame has y up as
// seen on the printed face: +z then points out of the paper, towards whoever looks at it
// (scene/chessboard.h), and the mark's square (0, 0) is at the bottom left.
void DrawBoard(cairo_t* cr, const ChessboardSpec& b, double x0, double y0) {
  const double s = b.square_mm;
  const double w = b.squares_x * s + 2 * b.margin_mm, h = b.squares_y * s + 2 * b.margin_mm;
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_rectangle(cr, x0, y0, w, h);
  cairo_fill(cr);
  // Board (x, y) -> page: squares span x in [-s, (squares_x - 1) s], y likewise.
  const double ox = x0 + b.margin_mm + s, oy = y0 + h - b.margin_mm - s;
  auto page_x = [&](double x) { return ox + x; };
  auto page_y = [&](double y) { return oy - y; };
  cairo_set_source_rgb(cr, 0, 0, 0);
  for (int r = 0; r < b.squares_y; ++r) {
    for (int c = 0; c < b.squares_x; ++c) {
      if ((r + c) % 2 != 0) continue;
      // Square (r, c): x in [(c - 1) s, c s], y in [(r - 1) s, r s].
      cairo_rectangle(cr, page_x((c - 1) * s), page_y(r * s), s, s);
    }
  }
  cairo_fill(cr);
  if (b.has_mark) {
    const Eigen::Vector3d m = b.MarkInBoard();
    cairo_set_source_rgb(cr, 1, 1, 1);
    cairo_arc(cr, page_x(m.x()), page_y(m.y()), b.mark_radius_mm, 0, 2 * M_PI);
    cairo_fill(cr);
  }
}

// Two lines under the board: what it is, and how to check the print's scale.
std::array<std::string, 2> Caption(const ChessboardSpec& b) {
  char what[160], check[160];
  std::snprintf(what, sizeof what, "ocelli board: %d x %d squares of %.2f mm%s", b.squares_x,
                b.squares_y, b.square_mm, b.has_mark ? ", mark at the lower left" : "");
  std::snprintf(check, sizeof check, "Print at 100 %%: a row of %d squares measures %.1f mm",
                b.squares_x, b.squares_x * b.square_mm);
  return {what, check};
}

Status Draw(const ChessboardSpec& b, const std::string& path, const std::string& ext,
            const Page& page, const DrawOptions& o) {
  const double bw = b.squares_x * b.square_mm + 2 * b.margin_mm;
  const double bh = b.squares_y * b.square_mm + 2 * b.margin_mm;
  cairo_surface_t* surface = nullptr;
  double scale = kPtPerMm;  // surface units per mm
  if (ext == ".pdf") {
    surface =
        cairo_pdf_surface_create(path.c_str(), page.width_mm * kPtPerMm, page.height_mm * kPtPerMm);
  } else if (ext == ".svg") {
    // In millimetres, so that the file says its true size (width="210mm").
    scale = 1;
    surface = cairo_svg_surface_create(path.c_str(), page.width_mm, page.height_mm);
    cairo_svg_surface_set_document_unit(surface, CAIRO_SVG_UNIT_MM);
  } else {
    scale = o.png_dpi / kMmPerInch;
    surface = cairo_image_surface_create(CAIRO_FORMAT_RGB24,
                                         static_cast<int>(std::lround(page.width_mm * scale)),
                                         static_cast<int>(std::lround(page.height_mm * scale)));
  }
  if (cairo_surface_status(surface) != CAIRO_STATUS_SUCCESS) {
    const std::string why = cairo_status_to_string(cairo_surface_status(surface));
    cairo_surface_destroy(surface);
    return Status::IoError(why);
  }
  cairo_t* cr = cairo_create(surface);
  cairo_scale(cr, scale, scale);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  const double x0 = (page.width_mm - bw) / 2;
  const double y0 = o.page_fit ? 0 : (page.height_mm - bh) / 2;
  DrawBoard(cr, b, x0, y0);
  if (o.caption_mm > 0) {
    cairo_set_source_rgb(cr, 0.25, 0.25, 0.25);
    cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr, o.caption_mm);
    const std::array<std::string, 2> lines = Caption(b);
    for (size_t i = 0; i < lines.size(); ++i) {
      cairo_move_to(cr, x0 + b.margin_mm, y0 + bh + (1.2 + 1.4 * i) * o.caption_mm);
      cairo_show_text(cr, lines[i].c_str());
    }
  }
  cairo_show_page(cr);
  cairo_status_t st = cairo_status(cr);
  cairo_destroy(cr);
  if (st == CAIRO_STATUS_SUCCESS && ext == ".png") {
    st = cairo_surface_write_to_png(surface, path.c_str());
  }
  cairo_surface_finish(surface);
  if (st == CAIRO_STATUS_SUCCESS) st = cairo_surface_status(surface);
  cairo_surface_destroy(surface);
  if (st != CAIRO_STATUS_SUCCESS) return Status::IoError(cairo_status_to_string(st));
  return Status::Ok();
}

}  // namespace

Status WriteBoardPrint(const ChessboardSpec& b, const std::string& path,
                       const BoardPrintOptions& o) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext != ".pdf" && ext != ".svg" && ext != ".png") {
    return Status::InvalidArgument(path + ": the board is written as .pdf, .svg or .png");
  }
  if (b.squares_x < 3 || b.squares_y < 3 || b.squares_x > 64 || b.squares_y > 64) {
    return Status::InvalidArgument("board: 3..64 squares per side");
  }
  if (!(b.square_mm > 0) || b.square_mm > 1000 || !(b.margin_mm >= 0) || b.margin_mm > 1000) {
    return Status::InvalidArgument("board: square size in (0, 1000] mm, margin in [0, 1000] mm");
  }
  if (b.has_mark && !(b.mark_radius_mm > 0 && 2 * b.mark_radius_mm < b.square_mm)) {
    return Status::InvalidArgument("board: the mark's diameter must be under a square's side");
  }
  if (ext == ".png" && !(o.png_dpi >= 10 && o.png_dpi <= 2400)) {
    return Status::InvalidArgument("board: PNG resolution in [10, 2400] dpi");
  }
  const double bw = b.squares_x * b.square_mm + 2 * b.margin_mm;
  const double bh = b.squares_y * b.square_mm + 2 * b.margin_mm;
  const double caption = o.caption_mm > 0 ? 4 * o.caption_mm : 0;
  Page page;
  if (o.page == "fit") {
    page = {bw, bh + caption};
  } else if (o.page == "a4" || o.page == "letter") {
    page = o.page == "a4" ? Page{210, 297} : Page{215.9, 279.4};
    // Landscape when the board is wider than tall.
    if (bw > bh) std::swap(page.width_mm, page.height_mm);
    if (bw > page.width_mm - 2 * kPrinterMarginMm ||
        bh + caption > page.height_mm - 2 * kPrinterMarginMm) {
      return Status::InvalidArgument("board: " + std::to_string(static_cast<int>(bw)) + " x " +
                                     std::to_string(static_cast<int>(bh)) + " mm does not fit " +
                                     o.page + " (use --page fit and a larger printer)");
    }
  } else {
    return Status::InvalidArgument("board: page '" + o.page + "' is none of a4, letter, fit");
  }
  if (ext == ".png" && page.width_mm * page.height_mm * std::pow(o.png_dpi / kMmPerInch, 2) > 4e8) {
    return Status::InvalidArgument("board: the PNG would exceed 400 megapixels; lower the dpi");
  }
  // Written under a temporary name with the same extension (cairo writes the file).
  return WriteFileAtomically(path, [&](const std::string& tmp) {
    const std::string with_ext = tmp + ext;
    DrawOptions d;
    static_cast<BoardPrintOptions&>(d) = o;
    d.page_fit = o.page == "fit";
    Status s = Draw(b, with_ext, ext, page, d);
    std::error_code ec;
    if (s.ok()) std::filesystem::rename(with_ext, tmp, ec);
    if (ec) s = Status::IoError(ec.message());
    if (!s.ok()) s = Status::IoError(path + ": " + s.message());
    if (!s.ok()) std::filesystem::remove(with_ext, ec);
    return s;
  });
}

}  // namespace ocelli
