// `ocelli calibrate intrinsics|rig|convert`: camera calibration (the work is in
// src/ocelli/calib; this file parses flags, reads images, prints and writes).
//
//   ocelli calibrate intrinsics --method zhang|tsai
//       (--images GLOB --board CxR --square MM | --correspondences FILE.csv --image-size WxH)
//       [--tsai-sensor DX_MM,DY_MM,NCX,NFX] [--tsai-solver willson|ceres] [--tsai-refine] [--model
//       zhang|zhang_inverse] --out FILE.yaml
//       [--json] [--residual-plot FILE.png]
//   ocelli calibrate rig --images DIR --board CxR --square MM --out RIG.yaml [--json]
//   ocelli calibrate wand (--images DIR | --detections FILE.csv) --intrinsics RIG.yaml
//       [--wand 0,A,B | --wand 0,L] [--noise PX] [--every N] [--coverage-png FILE.png]
//       --out RIG.yaml [--json]
//   ocelli calibrate world --rig RIG.yaml (--lframe-images DIR | --lframe FILE.csv |
//       --board-images DIR [--board-frame N] | --points FILE.csv) --out RIG.yaml [--json]
//   ocelli calibrate convert (--zhang-model Model.txt --zhang-data a.txt,b.txt,.. |
//       --willson FILE.dat) --out FILE.csv
// --board counts inner corners (OpenCV's convention): 7x7 is the papers' 8x8-square board,
// which has the orientation mark (--no-mark to ignore it); other sizes have none.
#include <glob.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "ocelli/app/folder_detection.h"
#include "ocelli/calib/board_detector.h"
#include "ocelli/calib/board_views.h"
#include "ocelli/calib/calibration_result.h"
#include "ocelli/calib/correspondences.h"
#include "ocelli/calib/residual_plot.h"
#include "ocelli/calib/rig_calibration.h"
#include "ocelli/calib/tsai.h"
#include "ocelli/calib/wand_calibration.h"
#include "ocelli/calib/wand_coverage_plot.h"
#include "ocelli/calib/world_frame.h"
#include "ocelli/calib/zhang.h"
#include "ocelli/camera/rig.h"
#include "ocelli/exe/command.h"
#include "ocelli/geometry/triangulation.h"
#include "ocelli/io/csv_tables.h"
#include "ocelli/util/atomic_file.h"
#include "ocelli/util/input_file.h"
#include "ocelli/util/string_util.h"

namespace ocelli {
namespace {

namespace fs = std::filesystem;

struct BoardFlags {
  std::string board = "7x7";
  double square_mm = 20.0;
  bool no_mark = false;
};

void AddBoardFlags(CLI::App* app, BoardFlags* b) {
  app->add_option("--board", b->board,
                  "inner corners CxR (7x7: the papers' 8x8-square board with its mark)")
      ->capture_default_str();
  app->add_option("--square", b->square_mm, "square size, mm")->capture_default_str();
  app->add_flag("--no-mark", b->no_mark, "the board has no orientation mark");
}

bool ParseSize(const std::string& s, int* a, int* b) {
  const std::vector<std::string> f = Split(s, 'x');
  if (f.size() != 2) return false;
  try {
    size_t p0, p1;
    *a = std::stoi(f[0], &p0);
    *b = std::stoi(f[1], &p1);
    return p0 == f[0].size() && p1 == f[1].size() && *a > 0 && *b > 0;
  } catch (...) {
    return false;
  }
}

Result<ChessboardSpec> MakeBoard(const BoardFlags& f) {
  int c, r;
  if (!ParseSize(f.board, &c, &r)) {
    return Status::InvalidArgument("--board '" + f.board +
                                   "': expected inner corners CxR, e.g. 7x7");
  }
  return BoardFromInnerCorners(c, r, f.square_mm, f.no_mark);
}

std::vector<std::string> Glob(const std::string& pattern) {
  std::vector<std::string> out;
  glob_t g;
  if (glob(pattern.c_str(), 0, nullptr, &g) == 0) {
    for (size_t i = 0; i < g.gl_pathc; ++i) out.emplace_back(g.gl_pathv[i]);
  }
  globfree(&g);
  std::sort(out.begin(), out.end());
  return out;
}

int Fail(const Status& s) {
  std::cerr << "ocelli calibrate: " << s.message() << "\n";
  // Bad input: 2; a failed write (disk full, no permission) or a calibration that has no
  // answer: 1.
  return s.code() == StatusCode::kDegenerate || s.code() == StatusCode::kInternal ||
                 s.code() == StatusCode::kIoError
             ? kExitFailure
             : kExitBadInput;
}

// ---- intrinsics ---------------------------------------------------------------------

struct IntrinsicsFlags {
  std::string method;
  std::string images;
  BoardFlags board;
  std::string correspondences;
  std::string image_size;
  std::string tsai_sensor = "0.023,0.023,576,576";
  std::string tsai_center;
  std::string tsai_solver = "willson";
  bool tsai_refine = false;
  std::string model = "zhang";
  bool fix_skew = false;
  std::string out;
  bool json = false;
  std::string residual_plot;
};

// Before the work: the folders the outputs go to can be written.
Status CheckOutputs(const std::vector<std::string>& files) {
  for (const std::string& f : files) {
    if (f.empty()) continue;
    if (Status s = CheckOutputFolder(fs::path(f).parent_path().string()); !s.ok())
      return Status::InvalidArgument(f + ": " + s.message());
    std::error_code ec;
    if (fs::is_directory(f, ec)) return Status::InvalidArgument(f + ": is a folder");
  }
  return Status::Ok();
}

// Writes the picture of a calibration just written to `out`. The calibration and its
// picture go together: without the picture, no calibration either.
Status WritePlotWith(const std::string& path, const cv::Mat& plot, const std::string& out) {
  std::vector<uchar> png;
  const std::string ext = fs::path(path).extension().string();
  Status s = cv::imencode(ext.empty() ? ".png" : ext, plot, png)
                 ? WriteTextFileAtomically(path, std::string(png.begin(), png.end()))
                 : Status::InvalidArgument(path + ": not an image file name (.png)");
  if (!s.ok()) {
    std::error_code ec;
    fs::remove(out, ec);
  }
  return s;
}

int RunIntrinsics(const IntrinsicsFlags& f) {
  if (Status s = CheckOutputs({f.out, f.residual_plot}); !s.ok()) return Fail(s);
  std::vector<ViewCorrespondences> views;
  std::vector<std::string> skipped;
  int width = 0, height = 0;
  if (!f.images.empty() == !f.correspondences.empty()) {
    return Fail(Status::InvalidArgument("give either --images or --correspondences"));
  }
  if (!f.correspondences.empty()) {
    if (!ParseSize(f.image_size, &width, &height)) {
      return Fail(Status::InvalidArgument("--correspondences needs --image-size WxH"));
    }
    Result<std::vector<ViewCorrespondences>> v = ReadCorrespondencesCsv(f.correspondences);
    if (!v.ok()) return Fail(v.status());
    views = std::move(*v);
  } else {
    Result<ChessboardSpec> board = MakeBoard(f.board);
    if (!board.ok()) return Fail(board.status());
    const std::vector<std::string> files = Glob(f.images);
    if (files.empty()) return Fail(Status::NotFound("--images '" + f.images + "' matches no file"));
    BoardDetectorOptions dopts;
    dopts.board = *board;
    Result<BoardViews> found = DetectBoardViews(files, dopts);
    if (!found.ok()) return Fail(found.status());
    views = std::move(found->views);
    width = found->width;
    height = found->height;
    skipped = std::move(found->skipped);
    for (const std::string& s : skipped) std::cerr << "skipped " << s << "\n";
  }
  if (!f.images.empty() && !f.image_size.empty()) {
    return Fail(Status::InvalidArgument("--image-size goes with --correspondences only"));
  }

  Result<CalibrationResult> result = Status::Internal("no method");
  if (f.method == "zhang") {
    ZhangOptions z;
    if (!CameraModelFromName(f.model, &z.model) ||
        (z.model != CameraModelId::kZhang && z.model != CameraModelId::kZhangInverse)) {
      return Fail(Status::InvalidArgument("--model must be zhang or zhang_inverse"));
    }
    z.fix_skew = f.fix_skew;
    result = CalibrateZhang(views, width, height, z);
  } else if (f.method == "tsai") {
    TsaiOptions t;
    const std::vector<std::string> s = Split(f.tsai_sensor, ',');
    double v[4];
    bool ok = s.size() == 4;
    for (int k = 0; ok && k < 4; ++k) {
      try {
        v[k] = std::stod(s[k]);
      } catch (...) {
        ok = false;
      }
    }
    if (!ok) return Fail(Status::InvalidArgument("--tsai-sensor: expected DX_MM,DY_MM,NCX,NFX"));
    t.sensor = {v[0], v[1], v[2], v[3]};
    if (!f.tsai_center.empty()) {
      const std::vector<std::string> c = Split(f.tsai_center, ',');
      try {
        if (c.size() != 2) throw 0;
        t.initial_cx = std::stod(c[0]);
        t.initial_cy = std::stod(c[1]);
      } catch (...) {
        return Fail(Status::InvalidArgument("--tsai-center: expected CX,CY"));
      }
    }
    if (f.tsai_solver == "willson") {
      t.solver = TsaiSolver::kWillson;
    } else if (f.tsai_solver == "ceres") {
      t.solver = TsaiSolver::kCeres;
    } else {
      return Fail(Status::InvalidArgument("--tsai-solver must be willson or ceres, got '" +
                                          f.tsai_solver + "'"));
    }
    t.refine = f.tsai_refine;
    result = CalibrateTsai(views, width, height, t);
  } else {
    return Fail(Status::InvalidArgument("--method must be zhang or tsai"));
  }
  if (!result.ok()) return Fail(result.status());

  // With --json, stdout carries the JSON object alone; the table goes to stderr.
  (f.json ? std::cerr : std::cout) << ResidualTable(result->views);
  Rig rig;
  rig.cameras.push_back(result->camera);
  rig.cameras[0].camera_id = CameraId(0);
  if (Status s = WriteRig(f.out, rig); !s.ok()) return Fail(s);
  if (!f.residual_plot.empty()) {
    const cv::Mat plot = DrawResidualPlot(width, height, views, result->views);
    if (Status s = WritePlotWith(f.residual_plot, plot, f.out); !s.ok()) return Fail(s);
  }
  if (f.json) {
    nlohmann::json j = CalibrationJson(*result);
    j["skipped"] = skipped;
    j["out"] = f.out;
    std::cout << j.dump() << "\n";
  } else {
    const auto& names = CameraModelParamNames(result->camera.model_id);
    std::cout << f.method << " (" << CameraModelName(result->camera.model_id) << "), "
              << views.size() << " views, rms " << result->rms_px << " px\n";
    for (size_t k = 0; k < names.size(); ++k) {
      std::cout << "  " << names[k] << " = " << result->camera.params[k];
      if (!result->param_stddev.empty() && result->param_stddev[k] > 0) {
        std::cout << " +- " << result->param_stddev[k];
      }
      std::cout << "\n";
    }
    std::cout << "wrote " << f.out << "\n";
  }
  return kExitOk;
}

// ---- rig ----------------------------------------------------------------------------

struct RigFlags {
  std::string images;
  BoardFlags board;
  std::string model = "opencv";
  int reference_frame = -1;
  std::string out;
  bool json = false;
};

int RunRig(const RigFlags& f) {
  if (Status s = CheckOutputs({f.out}); !s.ok()) return Fail(s);
  Result<ChessboardSpec> board = MakeBoard(f.board);
  if (!board.ok()) return Fail(board.status());
  RigCalibrationOptions opts;
  opts.board = *board;
  opts.reference_frame = f.reference_frame;
  if (!CameraModelFromName(f.model, &opts.model)) {
    return Fail(Status::InvalidArgument("--model '" + f.model + "' is not a camera model"));
  }
  BoardDetectorOptions dopts;
  dopts.board = *board;
  Result<RigBoardViews> found = DetectRigBoardViews(f.images, dopts);
  if (!found.ok()) return Fail(found.status());
  const std::vector<std::string>& skipped = found->skipped;
  for (const std::string& s : skipped) std::cerr << "skipped " << s << "\n";
  Result<RigCalibrationResult> res = CalibrateRig(found->cameras, found->observations, opts);
  if (!res.ok()) return Fail(res.status());

  // With --json, stdout carries the JSON object alone; the tables go to stderr.
  std::ostream& table = f.json ? std::cerr : std::cout;
  table << RigCalibrationTable(*res);
  res->rig.world_frame = "rig: the board of frame " + std::to_string(res->reference_frame) +
                         " in its own coordinates (no floor set)";
  if (Status s = WriteRig(f.out, res->rig); !s.ok()) return Fail(s);
  if (f.json) {
    nlohmann::json j = RigCalibrationJson(*res);
    j["out"] = f.out;
    j["skipped"] = skipped;
    std::cout << j.dump() << "\n";
  } else {
    std::cout << "rms " << res->rms_px << " px, world = board at frame " << res->reference_frame
              << "; wrote " << f.out << "\n";
  }
  return kExitOk;
}

// ---- wand and world ------------------------------------------------------------------

// Blobs per frame and rig camera index, from a detections CSV or from images (detected
// as `ocelli detect` does, into a temporary CSV).
using BlobsByFrame = std::map<int64_t, std::vector<std::vector<Eigen::Vector2d>>>;

Result<BlobsByFrame> LoadBlobs(const Rig& rig, const std::string& images,
                               const std::string& detections, int every, double min_radius_px) {
  std::string csv = detections;
  std::string temp;
  if (!images.empty()) {
    temp = (fs::temp_directory_path() /
            ("ocelli-calibrate-" + std::to_string(::getpid()) + "-detections.csv"))
               .string();
    FolderDetectionOptions d;
    d.in_dir = images;
    d.out_csv = temp;
    // A room's markers are small in the far cameras (20 mm at 4 m with f = 1100 px: a
    // radius of 2.75 px); the wand's line test and the L-frame's views across cameras
    // reject what else a lower size limit lets through.
    d.blob.min_radius_px = min_radius_px;
    Result<FolderDetectionSummary> r = DetectFolder(d);
    if (!r.ok()) return r.status();
    for (const std::string& e : r->errors) std::cerr << e << "\n";
    csv = temp;
  }
  Result<std::vector<DetectionRow>> rows = ReadDetectionsCsv(csv);
  if (!temp.empty()) {
    std::error_code ec;
    fs::remove(temp, ec);
  }
  if (!rows.ok()) return rows.status();
  BlobsByFrame out;
  for (const DetectionRow& r : *rows) {
    if (every > 1 && r.frame % every != 0) continue;
    const int c = rig.IndexOf(CameraId(r.camera));
    if (c < 0) {
      return Status::InvalidArgument("detections name camera " + std::to_string(r.camera) +
                                     ", which the rig does not have");
    }
    auto& per_cam = out[r.frame];
    per_cam.resize(rig.cameras.size());
    per_cam[c].emplace_back(r.u_px, r.v_px);
  }
  if (out.empty()) return Status::NotFound("no detections");
  return out;
}

Result<std::vector<double>> ParseNumbers(const std::string& flag, const std::string& s,
                                         size_t count) {
  std::vector<double> v;
  for (const std::string& f : Split(s, ',')) {
    try {
      const std::string t = Trim(f);
      size_t p;
      v.push_back(std::stod(t, &p));
      if (p != t.size()) throw std::invalid_argument(t);
    } catch (...) {
      return Status::InvalidArgument(flag + " '" + s + "': not a number list");
    }
  }
  if (count && v.size() != count) {
    return Status::InvalidArgument(flag + " '" + s + "': expected " + std::to_string(count) +
                                   " numbers");
  }
  return v;
}

struct WandFlags {
  std::string images, detections, intrinsics, out, coverage_png;
  std::string wand = "0,165,500";
  double noise_px = 0.2;
  int every = 1;
  double min_radius_px = 2.0;
  bool json = false;
};

int RunWand(const WandFlags& f) {
  if (Status s = CheckOutputs({f.out, f.coverage_png}); !s.ok()) return Fail(s);
  if (f.images.empty() == f.detections.empty()) {
    return Fail(Status::InvalidArgument("give either --images or --detections"));
  }
  // One rig file with every camera, or one camera file per camera (`calibrate
  // intrinsics` writes them): camera k is the k-th file's camera, its id k.
  Result<Rig> rig = Status::Internal("no intrinsics");
  const std::vector<std::string> files = Split(f.intrinsics, ',');
  if (files.size() == 1) {
    rig = ReadRig(f.intrinsics);
  } else {
    Rig all;
    for (size_t k = 0; k < files.size(); ++k) {
      Result<Rig> one = ReadRig(Trim(files[k]));
      if (!one.ok()) return Fail(one.status());
      Camera cam = one->cameras.front();
      cam.camera_id = CameraId(static_cast<int64_t>(k));
      all.cameras.push_back(cam);
    }
    rig = all;
  }
  if (!rig.ok()) return Fail(rig.status());
  WandCalibrationOptions opts;
  // The wand's marker count is the number of positions given: 0,L or 0,A,B.
  Result<std::vector<double>> off = ParseNumbers("--wand", f.wand, 0);
  if (!off.ok()) return Fail(off.status());
  if (std::string e = ValidateWandOffsets(*off); !e.empty()) {
    return Fail(Status::InvalidArgument("--wand '" + f.wand + "': " + e));
  }
  opts.offsets_mm = *off;
  opts.noise_px = f.noise_px;
  if (std::string e = opts.Validate(); !e.empty()) {
    return Fail(Status::InvalidArgument("--noise " + std::to_string(f.noise_px) + ": " + e));
  }
  Result<BlobsByFrame> blobs = LoadBlobs(*rig, f.images, f.detections, f.every, f.min_radius_px);
  if (!blobs.ok()) return Fail(blobs.status());
  std::vector<WandObservation> obs;
  for (const auto& [frame, per_cam] : *blobs) {
    for (size_t c = 0; c < per_cam.size(); ++c) {
      if (!per_cam[c].empty())
        obs.push_back({static_cast<int>(frame), static_cast<int>(c), per_cam[c]});
    }
  }
  Result<WandCalibrationResult> res = CalibrateWand(*rig, obs, opts);
  if (!res.ok()) return Fail(res.status());
  (f.json ? std::cerr : std::cout) << WandCalibrationReport(*res);
  if (Status s = WriteRig(f.out, res->rig); !s.ok()) return Fail(s);
  if (!f.coverage_png.empty()) {
    if (Status s = WritePlotWith(f.coverage_png, DrawWandCoverage(*res), f.out); !s.ok())
      return Fail(s);
  }
  if (f.json) {
    nlohmann::json j = WandCalibrationJson(*res);
    j["out"] = f.out;
    if (!f.coverage_png.empty()) j["coverage_png"] = f.coverage_png;
    std::cout << j.dump() << "\n";
  } else {
    std::cout << "rms " << res->quality.rms_px << " px; world = the frame of camera "
              << res->rig.cameras[res->root_camera].camera_id.value
              << " until `ocelli calibrate world` sets the floor; wrote " << f.out << "\n";
  }
  return kExitOk;
}

struct WorldFlags {
  std::string rig, out;
  std::string lframe_images, lframe;
  std::string lframe_markers;  // "x,y,z;x,y,z;..."
  std::string board_images;
  int board_frame = 0;
  BoardFlags board;
  std::string points;
  double min_radius_px = 2.0;
  bool json = false;
};

// Known points: CSV with header x_mm,y_mm,z_mm,world_x_mm,world_y_mm,world_z_mm (measured
// in the rig's frame, then known in the user's).
Status ReadPointPairs(const std::string& path, std::vector<Eigen::Vector3d>* measured,
                      std::vector<Eigen::Vector3d>* known) {
  if (Status s = CheckInputFile(path); !s.ok()) return s;
  std::string text;
  if (!ReadTextFile(path, &text)) return Status::IoError(path + ": cannot be read");
  std::istringstream in(text);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (Trim(line).empty() || line[0] == '#') continue;
    if (n == 1 && line.find("x_mm") != std::string::npos) continue;
    Result<std::vector<double>> v = ParseNumbers(path + ":" + std::to_string(n), line, 6);
    if (!v.ok()) return v.status();
    measured->emplace_back((*v)[0], (*v)[1], (*v)[2]);
    known->emplace_back((*v)[3], (*v)[4], (*v)[5]);
  }
  return Status::Ok();
}

int RunWorld(const WorldFlags& f) {
  if (Status s = CheckOutputs({f.out}); !s.ok()) return Fail(s);
  const int sources =
      !f.lframe_images.empty() + !f.lframe.empty() + !f.board_images.empty() + !f.points.empty();
  if (sources != 1) {
    return Fail(
        Status::InvalidArgument("give one of --lframe-images, --lframe, --board-images, --points"));
  }
  Result<Rig> rig = ReadRig(f.rig);
  if (!rig.ok()) return Fail(rig.status());
  std::vector<Eigen::Vector3d> measured, known;
  std::string note;
  int frames_used = 0;
  if (!f.points.empty()) {
    if (Status s = ReadPointPairs(f.points, &measured, &known); !s.ok()) return Fail(s);
    note = "known points: " + std::to_string(known.size()) + " from " + f.points;
  } else if (!f.board_images.empty()) {
    Result<ChessboardSpec> board = MakeBoard(f.board);
    if (!board.ok()) return Fail(board.status());
    BoardDetectorOptions dopts;
    dopts.board = *board;
    Result<RigBoardViews> found = DetectRigBoardViews(f.board_images, dopts);
    if (!found.ok()) return Fail(found.status());
    std::vector<int> cams;
    std::vector<const BoardObservation*> views;
    for (const BoardObservation& o : found->observations) {
      if (o.frame != f.board_frame) continue;
      const int c = rig->IndexOf(found->cameras[o.camera].id);
      if (c < 0) continue;
      cams.push_back(c);
      views.push_back(&o);
    }
    if (cams.size() < 2) {
      return Fail(Status::Degenerate("the board of frame " + std::to_string(f.board_frame) +
                                     " was found by " + std::to_string(cams.size()) +
                                     " camera(s), need >= 2"));
    }
    const std::vector<Eigen::Vector3d> model = FloorBoardCornersInWorld(*board);
    for (int k = 0; k < board->num_corners(); ++k) {
      std::vector<Matrix34d> P;
      std::vector<Eigen::Vector2d> xy;
      for (size_t i = 0; i < cams.size(); ++i) {
        P.push_back(rig->cameras[cams[i]].cam_from_world.ToMatrix3x4());
        xy.push_back(rig->cameras[cams[i]].CamFromImg(views[i]->corners[k]));
      }
      Result<Eigen::Vector3d> X = TriangulateDlt(P, xy);
      if (!X.ok()) continue;
      measured.push_back(*X);
      known.push_back(model[k]);
    }
    frames_used = 1;
    note = "floor board: frame " + std::to_string(f.board_frame) + " of " + f.board_images + ", " +
           std::to_string(cams.size()) + " cameras";
  } else {
    LFrameSpec spec;
    if (!f.lframe_markers.empty()) {
      spec.markers_mm.clear();
      for (const std::string& m : Split(f.lframe_markers, ';')) {
        Result<std::vector<double>> v = ParseNumbers("--lframe-markers", m, 3);
        if (!v.ok()) return Fail(v.status());
        spec.markers_mm.emplace_back((*v)[0], (*v)[1], (*v)[2]);
      }
    }
    if (std::string e = spec.Validate(); !e.empty()) {
      return Fail(Status::InvalidArgument("--lframe-markers: " + e));
    }
    Result<BlobsByFrame> blobs = LoadBlobs(*rig, f.lframe_images, f.lframe, 1, f.min_radius_px);
    if (!blobs.ok()) return Fail(blobs.status());
    // Each frame's markers triangulated and labelled; their means aligned.
    known = spec.markers_mm;
    std::vector<Eigen::Vector3d> sum(known.size(), Eigen::Vector3d::Zero());
    for (auto& [frame, per_cam] : *blobs) {
      per_cam.resize(rig->cameras.size());
      const std::vector<Eigen::Vector3d> pts = TriangulateBlobs(*rig, per_cam);
      Result<PointAlignment> a = AlignUnlabelled(pts, known);
      if (!a.ok() || a->worst_mm > 5) continue;
      for (size_t m = 0; m < known.size(); ++m) sum[m] += pts[a->source_of_target[m]];
      ++frames_used;
    }
    if (frames_used == 0) {
      return Fail(Status::Degenerate("no frame shows the L-frame's " +
                                     std::to_string(known.size()) + " markers in >= 3 cameras"));
    }
    for (Eigen::Vector3d& p : sum) p /= frames_used;
    measured = sum;
    note = "L-frame: " + std::to_string(known.size()) + " markers, " + std::to_string(frames_used) +
           " frames of " + (f.lframe.empty() ? f.lframe_images : f.lframe);
  }
  Result<PointAlignment> a = AlignPoints(measured, known);
  if (!a.ok()) return Fail(a.status());
  char fit[96];
  std::snprintf(fit, sizeof(fit), "; fit rms %.4f mm, worst %.4f mm", a->rms_mm, a->worst_mm);
  note += fit;
  const Rig out = TransformRig(*rig, a->target_from_source, note);
  if (Status s = WriteRig(f.out, out); !s.ok()) return Fail(s);
  if (f.json) {
    nlohmann::json j;
    j["method"] = "world";
    j["world_frame"] = note;
    j["points"] = known.size();
    j["frames"] = frames_used;
    j["fit_rms_mm"] = a->rms_mm;
    j["fit_worst_mm"] = a->worst_mm;
    const Eigen::Matrix4d M = a->target_from_source.ToMatrix4();
    j["world_from_rig"] = std::vector<double>(M.data(), M.data() + 16);  // column major
    j["out"] = f.out;
    std::cout << j.dump() << "\n";
  } else {
    std::cout << note << "\nwrote " << f.out << "\n";
  }
  return kExitOk;
}

// ---- convert ------------------------------------------------------------------------

struct ConvertFlags {
  std::string zhang_model;
  std::string zhang_data;
  std::string willson;
  std::string out;
};

int RunConvert(const ConvertFlags& f) {
  std::vector<ViewCorrespondences> views;
  if (!f.willson.empty() == !f.zhang_model.empty()) {
    return Fail(Status::InvalidArgument("give either --willson or --zhang-model/--zhang-data"));
  }
  if (!f.willson.empty()) {
    Result<ViewCorrespondences> v = ReadWillsonCd(f.willson);
    if (!v.ok()) return Fail(v.status());
    views.push_back(std::move(*v));
  } else {
    std::vector<std::string> data;
    for (const std::string& s : Split(f.zhang_data, ',')) {
      if (!Trim(s).empty()) data.push_back(Trim(s));
    }
    if (data.empty()) return Fail(Status::InvalidArgument("--zhang-data needs the data files"));
    Result<std::vector<ViewCorrespondences>> v = ReadZhangData(f.zhang_model, data);
    if (!v.ok()) return Fail(v.status());
    views = std::move(*v);
  }
  if (Status s = WriteCorrespondencesCsv(f.out, views); !s.ok()) return Fail(s);
  size_t n = 0;
  for (const auto& v : views) n += v.points.size();
  std::cout << "wrote " << f.out << ": " << views.size() << " views, " << n << " points\n";
  return kExitOk;
}

std::function<int()> SetupCalibrate(CLI::App* app) {
  auto in = std::make_shared<IntrinsicsFlags>();
  auto rig = std::make_shared<RigFlags>();
  auto conv = std::make_shared<ConvertFlags>();
  auto wand = std::make_shared<WandFlags>();
  auto world = std::make_shared<WorldFlags>();

  CLI::App* a = app->add_subcommand("intrinsics", "one camera by Zhang's or Tsai's method");
  a->add_option("--method", in->method, "zhang | tsai")->required();
  a->add_option("--images", in->images, "glob of board images, e.g. 'cam0/*.png'");
  AddBoardFlags(a, &in->board);
  a->add_option("--correspondences", in->correspondences, "CSV view,x,y,z,u,v");
  a->add_option("--image-size", in->image_size, "WxH, with --correspondences");
  a->add_option("--tsai-sensor", in->tsai_sensor, "Tsai: DX_MM,DY_MM,NCX,NFX")
      ->capture_default_str();
  a->add_option("--tsai-center", in->tsai_center,
                "Tsai: image centre CX,CY for the first stage (default: the image centre)");
  a->add_option("--tsai-solver", in->tsai_solver,
                "Tsai: willson (his MINPACK stages, his answers; one view) | ceres (one "
                "optimisation to the minimum; several views)")
      ->capture_default_str();
  a->add_flag("--tsai-refine", in->tsai_refine,
              "Tsai: after Willson's stages, go on to the minimum with Ceres");
  a->add_option("--model", in->model, "Zhang: zhang | zhang_inverse (the papers' modified model)")
      ->capture_default_str();
  a->add_flag("--fix-skew", in->fix_skew, "Zhang: gamma = 0 (as OpenCV)");
  a->add_option("--out", in->out, "camera file (YAML, rig format)")->required();
  a->add_flag("--json", in->json, "print one JSON object");
  a->add_option("--residual-plot", in->residual_plot, "PNG of the residual vectors");

  CLI::App* r = app->add_subcommand("rig", "every camera in one world frame from board images");
  r->add_option("--images", rig->images, "directory with cam<k>/<frame>.png (as ocelli sim writes)")
      ->required();
  AddBoardFlags(r, &rig->board);
  r->add_option("--model", rig->model, "opencv | zhang | zhang_inverse")->capture_default_str();
  r->add_option("--reference-frame", rig->reference_frame,
                "the frame whose board pose is the world (default: seen by the most cameras)");
  r->add_option("--out", rig->out, "rig file (YAML)")->required();
  r->add_flag("--json", rig->json, "print one JSON object");

  CLI::App* w = app->add_subcommand(
      "wand", "every camera's pose from a 2- or 3-marker wand waved through the volume");
  w->add_option("--images", wand->images, "directory with cam<k>/<frame>.png");
  w->add_option("--detections", wand->detections, "detections CSV of every camera");
  w->add_option("--intrinsics", wand->intrinsics,
                "rig file with every camera's intrinsics (poses ignored), or camera files "
                "cam0.yaml,cam1.yaml,... (camera k = the k-th file)")
      ->required();
  w->add_option("--wand", wand->wand,
                "the markers' positions along the wand, mm: 0,A,B (3 markers) or 0,L (2 "
                "markers, L apart)")
      ->capture_default_str();
  w->add_option("--noise", wand->noise_px, "expected detection noise, px")->capture_default_str();
  w->add_option("--every", wand->every, "use every N-th frame")->capture_default_str();
  w->add_option("--min-radius", wand->min_radius_px, "--images: smallest marker radius, px")
      ->capture_default_str();
  w->add_option("--out", wand->out, "rig file (YAML)")->required();
  w->add_option("--coverage-png", wand->coverage_png,
                "PNG of where in the volume the wand was seen (top and side views)");
  w->add_flag("--json", wand->json, "print one JSON object");

  CLI::App* wo = app->add_subcommand(
      "world", "set the world frame: floor L-frame, floor board or known points");
  wo->add_option("--rig", world->rig, "calibrated rig file")->required();
  wo->add_option("--lframe-images", world->lframe_images,
                 "directory with cam<k>/<frame>.png of the L-frame");
  wo->add_option("--lframe", world->lframe, "detections CSV of the L-frame");
  wo->add_option("--lframe-markers", world->lframe_markers,
                 "the L-frame's marker centres in the world, mm: 'x,y,z;x,y,z;...' (default "
                 "0,0,10;200,0,10;500,0,10;0,300,10)");
  wo->add_option("--board-images", world->board_images,
                 "directory with cam<k>/<frame>.png of the board lying on the floor");
  wo->add_option("--board-frame", world->board_frame, "the frame with the board on the floor")
      ->capture_default_str();
  AddBoardFlags(wo, &world->board);
  wo->add_option("--points", world->points,
                 "CSV x_mm,y_mm,z_mm,world_x_mm,world_y_mm,world_z_mm: >= 3 points measured "
                 "with the rig and known in the world");
  wo->add_option("--min-radius", world->min_radius_px,
                 "--lframe-images: smallest marker radius, px")
      ->capture_default_str();
  wo->add_option("--out", world->out, "rig file (YAML)")->required();
  wo->add_flag("--json", world->json, "print one JSON object");

  CLI::App* c =
      app->add_subcommand("convert", "Zhang's or Willson's data files to correspondences CSV");
  c->add_option("--zhang-model", conv->zhang_model, "Zhang's Model.txt");
  c->add_option("--zhang-data", conv->zhang_data, "Zhang's data files, comma-separated");
  c->add_option("--willson", conv->willson, "Willson's *_cd.dat");
  c->add_option("--out", conv->out, "correspondences CSV")->required();

  app->require_subcommand(1);
  return [=]() {
    if (a->parsed()) return RunIntrinsics(*in);
    if (r->parsed()) return RunRig(*rig);
    if (w->parsed()) return RunWand(*wand);
    if (wo->parsed()) return RunWorld(*world);
    return RunConvert(*conv);
  };
}

OCELLI_REGISTER_COMMAND("calibrate", "calibrate cameras (Zhang, Tsai) and the rig", SetupCalibrate);

}  // namespace
}  // namespace ocelli
