#include "ocelli/experiment/accuracy.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "ocelli/calib/board_detector.h"
#include "ocelli/recon/triangulate.h"
#include "ocelli/sim/scenario.h"
#include "ocelli/util/atomic_file.h"
#include "ocelli/util/input_file.h"

namespace ocelli {

namespace fs = std::filesystem;

namespace {

// Table 1 of Bamrungthai & Sangveraphunsiri (mm). Cameras in the papers' order of serial numbers
// 7410265, 7411015, 7411064, 7411065 are our cameras 0, 1, 2, 3.
struct PaperRow {
  std::vector<int> cameras;
  double mean, std, max;
};
const std::vector<PaperRow>& PaperTable() {
  static const std::vector<PaperRow> rows = {
      {{0, 1, 2, 3}, 0.0831, 0.0335, 0.1810}, {{1, 2, 3}, 0.1097, 0.0748, 0.3290},
      {{0, 2, 3}, 0.0934, 0.0370, 0.2000},    {{0, 1, 3}, 0.0892, 0.0369, 0.1990},
      {{0, 1, 2}, 0.0747, 0.0339, 0.1660},    {{0, 1}, 0.1131, 0.0636, 0.3010},
      {{0, 2}, 0.1922, 0.1606, 0.6580},       {{0, 3}, 0.1031, 0.0594, 0.3030},
      {{1, 2}, 0.1051, 0.0483, 0.2350},       {{2, 3}, 0.0816, 0.0292, 0.1490},
  };
  return rows;
}

void Stats(const std::vector<double>& e, double* mean, double* std, double* max) {
  *mean = *std = *max = 0;
  if (e.empty()) return;
  for (double v : e) *mean += v;
  *mean /= e.size();
  for (double v : e) {
    *std += (v - *mean) * (v - *mean);
    *max = std::max(*max, v);
  }
  *std = e.size() > 1 ? std::sqrt(*std / (e.size() - 1)) : 0.0;
}

std::string Fmt(double v) {
  if (v < 0) return "—";
  char b[32];
  std::snprintf(b, sizeof(b), "%.4f", v);
  return b;
}

std::string CameraList(const std::vector<int>& c) {
  std::string s;
  for (size_t i = 0; i < c.size(); ++i) s += (i ? " " : "") + std::to_string(c[i]);
  return s;
}

cv::Mat DrawPlot(const AccuracyReport& rep) {
  const int w = 900, h = 420, left = 70, bottom = 90, top = 40;
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  double vmax = 0;
  for (const auto& r : rep.rows)
    vmax = std::max({vmax, r.lm_mean_mm, r.dlt_mean_mm, r.paper_mean_mm});
  vmax = std::max(vmax * 1.15, 1e-3);
  const int n = static_cast<int>(rep.rows.size());
  const double slot = double(w - left - 20) / std::max(n, 1);
  auto y_of = [&](double v) { return int(h - bottom - (h - bottom - top) * v / vmax); };
  cv::line(img, {left, top}, {left, h - bottom}, {0, 0, 0});
  cv::line(img, {left, h - bottom}, {w - 10, h - bottom}, {0, 0, 0});
  for (int k = 0; k <= 4; ++k) {
    const double v = vmax * k / 4;
    cv::putText(img, Fmt(v), {5, y_of(v) + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0});
    cv::line(img, {left - 4, y_of(v)}, {left, y_of(v)}, {0, 0, 0});
  }
  const cv::Scalar colours[3] = {{200, 120, 40}, {60, 160, 60}, {60, 60, 220}};
  for (int i = 0; i < n; ++i) {
    const auto& r = rep.rows[i];
    const double vals[3] = {r.dlt_mean_mm, r.lm_mean_mm, r.paper_mean_mm};
    for (int b = 0; b < 3; ++b) {
      if (vals[b] < 0) continue;
      const int x0 = int(left + i * slot + 6 + b * (slot - 12) / 3);
      const int x1 = int(x0 + (slot - 12) / 3 - 2);
      cv::rectangle(img, {x0, y_of(vals[b])}, {x1, h - bottom}, colours[b], cv::FILLED);
    }
    cv::putText(img, CameraList(r.cameras), {int(left + i * slot + 4), h - bottom + 18},
                cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0});
  }
  cv::putText(img, "mean corner error (mm) per camera subset", {left, 25}, cv::FONT_HERSHEY_SIMPLEX,
              0.6, {0, 0, 0});
  const char* names[3] = {"ours, linear LS", "ours, LM", "paper (Table 1)"};
  for (int b = 0; b < 3; ++b) {
    cv::rectangle(img, {left + b * 200, h - 40}, {left + b * 200 + 14, h - 26}, colours[b],
                  cv::FILLED);
    cv::putText(img, names[b], {left + b * 200 + 20, h - 28}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                {0, 0, 0});
  }
  return img;
}

}  // namespace

nlohmann::json AccuracyReport::ToJson() const {
  nlohmann::json j;
  j["board_poses"] = board_poses;
  j["images"] = images;
  j["images_with_board"] = images_with_board;
  j["calibration"] = calibration;
  for (const auto& r : rows) {
    j["rows"].push_back({{"cameras", r.cameras},
                         {"corners", r.corners},
                         {"dlt_mean_mm", r.dlt_mean_mm},
                         {"dlt_std_mm", r.dlt_std_mm},
                         {"dlt_max_mm", r.dlt_max_mm},
                         {"lm_mean_mm", r.lm_mean_mm},
                         {"lm_std_mm", r.lm_std_mm},
                         {"lm_max_mm", r.lm_max_mm},
                         {"paper_mean_mm", r.paper_mean_mm},
                         {"paper_std_mm", r.paper_std_mm},
                         {"paper_max_mm", r.paper_max_mm}});
  }
  return j;
}

Result<AccuracyReport> RunAccuracyExperiment(const AccuracyOptions& options) {
  if (!options.out_dir.empty()) {
    // Before the work: a report folder that cannot be made or written is found now,
    // not after the experiment.
    if (Status s = CheckOutputFolder(options.out_dir); !s.ok()) return s;
  }
  auto scenario = LoadScenario(options.scenario);
  if (!scenario.ok()) return scenario.status();
  if (!scenario->IsBoard()) {
    return Status::InvalidArgument(options.scenario + ": not a board scenario");
  }
  AccuracyReport rep;
  Rig rig = scenario->rig;
  rep.calibration = "the simulator's true rig (" + options.scenario + ")";
  if (!options.rig_path.empty()) {
    auto r = ReadRig(options.rig_path);
    if (!r.ok()) return r.status();
    if (r->cameras.size() != rig.cameras.size()) {
      return Status::InvalidArgument(options.rig_path + ": has " +
                                     std::to_string(r->cameras.size()) + " cameras, the scenario " +
                                     std::to_string(rig.cameras.size()));
    }
    rig = *r;
    // The errors are measured in the simulator's world: the rig must have been put in it
    // (`ocelli calibrate world`, e.g. from the board lying on the floor), which its file
    // records; a rig without that note is compared as it is, and said so.
    rep.calibration = "rig file " + options.rig_path + "; world frame: " +
                      (rig.world_frame.empty() ? "not recorded (set it with `ocelli calibrate "
                                                 "world`: errors include any offset of the "
                                                 "rig's frame from the simulator's)"
                                               : rig.world_frame);
  }
  const int ncam = static_cast<int>(rig.cameras.size());
  BoardDetectorOptions bopts;
  bopts.board = scenario->board;

  // corners[pose][camera] (empty when not found), truth[pose].
  const int poses = scenario->NumFrames();
  rep.board_poses = poses;
  std::vector<std::vector<std::vector<Eigen::Vector2d>>> corners(poses);
  std::vector<std::vector<Eigen::Vector3d>> truth(poses);
  for (int k = 0; k < poses; ++k) {
    truth[k] = scenario->BoardCornersInWorld(k);
    corners[k].resize(ncam);
    for (int c = 0; c < ncam; ++c) {
      const int sc = scenario->rig.IndexOf(rig.cameras[c].camera_id);
      if (sc < 0) return Status::InvalidArgument("rig camera not in the scenario");
      const cv::Mat img = scenario->RenderCamera(k, sc, options.seed);
      ++rep.images;
      auto det = DetectBoard(img, bopts);
      if (det.ok() && det->oriented) {
        corners[k][c] = det->corners;
        ++rep.images_with_board;
      }
    }
  }

  // Subsets: all, every 3, every 2 (in the papers' order: by size, then lexicographic).
  std::vector<std::vector<int>> subsets;
  for (int size = ncam; size >= 2; --size) {
    std::vector<bool> pick(ncam, false);
    std::fill(pick.begin(), pick.begin() + size, true);
    do {
      std::vector<int> s;
      for (int i = 0; i < ncam; ++i)
        if (pick[i]) s.push_back(i);
      subsets.push_back(s);
    } while (std::prev_permutation(pick.begin(), pick.end()));
  }
  const std::vector<CameraProjector> projectors = MakeProjectors(rig);
  TriangulationOptions lm_opts, dlt_opts;
  lm_opts.lm_start = TriangulationOptions::LmStart::kDlt;  // the papers' LS + LM
  dlt_opts.refine_lm = false;
  for (const auto& subset : subsets) {
    AccuracyRow row;
    for (int i : subset) row.cameras.push_back(static_cast<int>(rig.cameras[i].camera_id.value));
    std::vector<double> e_dlt, e_lm;
    for (int k = 0; k < poses; ++k) {
      for (size_t j = 0; j < truth[k].size(); ++j) {
        std::vector<const CameraProjector*> views;
        std::vector<Eigen::Vector2d> uv;
        for (int i : subset) {
          if (corners[k][i].size() != truth[k].size()) continue;
          views.push_back(&projectors[i]);
          uv.push_back(corners[k][i][j]);
        }
        if (views.size() < 2) continue;
        auto lm = TriangulatePoint(views, uv, lm_opts);
        auto dlt = TriangulatePoint(views, uv, dlt_opts);
        if (!lm.ok() || !dlt.ok()) continue;
        e_lm.push_back((lm->p_in_world - truth[k][j]).norm());
        e_dlt.push_back((dlt->p_in_world - truth[k][j]).norm());
      }
    }
    row.corners = static_cast<int>(e_lm.size());
    Stats(e_dlt, &row.dlt_mean_mm, &row.dlt_std_mm, &row.dlt_max_mm);
    Stats(e_lm, &row.lm_mean_mm, &row.lm_std_mm, &row.lm_max_mm);
    for (const PaperRow& p : PaperTable()) {
      if (p.cameras == row.cameras) {
        row.paper_mean_mm = p.mean;
        row.paper_std_mm = p.std;
        row.paper_max_mm = p.max;
      }
    }
    rep.rows.push_back(row);
  }

  if (!options.out_dir.empty()) {
    std::error_code ec;
    const bool existed = fs::exists(options.out_dir, ec);
    fs::create_directories(options.out_dir, ec);
    if (ec) return Status::IoError(options.out_dir + ": " + ec.message());
    const fs::path dir(options.out_dir);
    // Composed in memory, then each file written atomically with every write checked; a
    // report that cannot be written whole leaves none of its files.
    std::ostringstream csv, md;
    csv << "cameras,corners,ls_mean_mm,ls_std_mm,ls_max_mm,lm_mean_mm,lm_std_mm,lm_max_mm,"
           "paper_mean_mm,paper_std_mm,paper_max_mm\n";
    for (const auto& r : rep.rows) {
      csv << CameraList(r.cameras) << "," << r.corners << "," << Fmt(r.dlt_mean_mm) << ","
          << Fmt(r.dlt_std_mm) << "," << Fmt(r.dlt_max_mm) << "," << Fmt(r.lm_mean_mm) << ","
          << Fmt(r.lm_std_mm) << "," << Fmt(r.lm_max_mm) << ","
          << (r.paper_mean_mm < 0 ? "" : Fmt(r.paper_mean_mm)) << ","
          << (r.paper_std_mm < 0 ? "" : Fmt(r.paper_std_mm)) << ","
          << (r.paper_max_mm < 0 ? "" : Fmt(r.paper_max_mm)) << "\n";
    }
    md << "# Accuracy: the papers' Table 1, reproduced\n\n"
       << "The 7x7 inner corners of the 8x8-square, 20 mm board (`" << options.scenario << "`, "
       << rep.board_poses << " poses, " << rep.images_with_board << " of " << rep.images
       << " images with the board found and oriented by its mark) "
       << "reconstructed from the corners our board detector found, with every subset of "
       << "the four cameras. Error = distance to the true corner position.\n\n"
       << "Calibration used: " << rep.calibration << ".\n\n"
       << "Cameras 0-3 stand for the papers' 7410265, 7411015, 7411064, 7411065. "
       << "\"LS\" is the papers' linear least-squares triangulation, \"LM\" adds "
       << "Levenberg-Marquardt on the reprojection error. The papers' cameras were real "
       << "PixeLINK cameras with real calibration error; ours are simulated with the "
       << "image noise of the scenario, so the comparison shows the method, not the rig.\n\n"
       << "| cameras | corners | LS mean | LS std | LS max | LM mean | LM std | LM max | "
          "paper mean | paper std | paper max |\n"
       << "|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (const auto& r : rep.rows) {
      md << "| " << CameraList(r.cameras) << " | " << r.corners << " | " << Fmt(r.dlt_mean_mm)
         << " | " << Fmt(r.dlt_std_mm) << " | " << Fmt(r.dlt_max_mm) << " | " << Fmt(r.lm_mean_mm)
         << " | " << Fmt(r.lm_std_mm) << " | " << Fmt(r.lm_max_mm) << " | " << Fmt(r.paper_mean_mm)
         << " | " << Fmt(r.paper_std_mm) << " | " << Fmt(r.paper_max_mm) << " |\n";
    }
    md << "\nAll figures in mm. The papers did not publish the subset (1 3) "
          "(7411015 + 7411065).\n\n![mean error per subset](accuracy.png)\n";
    std::vector<uchar> png;
    if (!cv::imencode(".png", DrawPlot(rep), png))
      return Status::Internal("accuracy.png: cannot be encoded");
    const std::vector<std::pair<std::string, std::string>> files = {
        {"accuracy.csv", csv.str()},
        {"report.md", md.str()},
        {"accuracy.png", std::string(png.begin(), png.end())}};
    for (size_t k = 0; k < files.size(); ++k) {
      Status s = WriteTextFileAtomically((dir / files[k].first).string(), files[k].second);
      if (s.ok()) continue;
      for (size_t j = 0; j < k; ++j) fs::remove(dir / files[j].first, ec);
      if (!existed) fs::remove(dir, ec);
      return s;
    }
  }
  return rep;
}

}  // namespace ocelli
