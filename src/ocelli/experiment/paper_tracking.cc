#include "ocelli/experiment/paper_tracking.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "ocelli/capture/sim_source.h"
#include "ocelli/experiment/accuracy.h"
#include "ocelli/experiment/calibrated_rig.h"
#include "ocelli/pipeline/tracker.h"
#include "ocelli/sim/scenario.h"
#include "ocelli/util/atomic_file.h"
#include "ocelli/util/process.h"

namespace ocelli {
namespace {

namespace fs = std::filesystem;

// Which figure of which paper shows each run ("" where neither published it).
struct PaperFigure {
  const char* run;
  const char* figures;
};
constexpr PaperFigure kFigures[] = {
    {"paper-scurve-y-1",
     "paper 1 fig. 10, paper 2 fig. 15: linear motion with an s-curve velocity profile along y "
     "(20 mm/s^2, 40 mm/s, 300 mm)"},
    {"paper-circle-xy-1", "paper 1 fig. 11, paper 2 fig. 9: a circle of 100 mm in the XY plane"},
    {"paper-circle-yz-1", "paper 1 fig. 12, paper 2 fig. 10: a circle of 100 mm in the YZ plane"},
    {"paper-circle-zx-1", "paper 2 fig. 11: a circle of 100 mm in the ZX plane"},
    {"paper-helix-z-1", "paper 1 fig. 13, paper 2 fig. 12: a helix about z"},
    {"paper-helix-x-1", "paper 1 fig. 14, paper 2 fig. 13: a helix about x"},
    {"paper-helix-y-1", "paper 2 fig. 14: a helix about y"},
    {"paper-scurve-y-3", "not in the papers (three spheres on the s-curve)"},
    {"paper-circle-xy-3", "paper 1 fig. 16: three spheres on a circle in the XY plane"},
    {"paper-circle-yz-3", "paper 1 fig. 15: three spheres on a circle in the YZ plane"},
    {"paper-circle-zx-3", "not in the papers (three spheres, ZX plane)"},
    {"paper-helix-z-3", "paper 1 fig. 18: three spheres on a helix about z"},
    {"paper-helix-x-3", "paper 1 fig. 17: three spheres on a helix about x"},
    {"paper-helix-y-3", "not in the papers (three spheres, helix about y)"},
};

struct Sample {
  double t = 0;
  int marker = 0;
  Eigen::Vector3d true_p, true_v, p, v;
  bool measured = false;
};

struct Stat {
  double sum = 0, sum2 = 0, max = 0;
  int64_t n = 0;
  void Add(double x) {
    sum += x;
    sum2 += x * x;
    max = std::max(max, x);
    ++n;
  }
  double Mean() const { return n ? sum / n : 0; }
  double Sd() const {
    return n > 1 ? std::sqrt(std::max(0.0, (sum2 - sum * sum / n) / (n - 1))) : 0;
  }
};

std::string Fmt(double x, int digits = 4) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << x;
  return s.str();
}

// One gnuplot script for a run's four plots (PNG through the cairo terminal).
std::string GnuplotScript(const std::string& run, int markers) {
  std::ostringstream g;
  g << "set datafile separator ','\n"
    << "set terminal pngcairo size 1000,750 font 'sans,10'\n"
    << "set key outside right top\nset grid\n";
  // Columns: 1 t, 2 marker, 3-5 true p, 6-8 measured p, 9-11 true v, 12-14 measured v,
  // 15 position error, 16 velocity error (NaN where not measured).
  auto per_marker = [&](int col_true, int col_meas, const std::string& what) {
    std::ostringstream p;
    for (int m = 0; m < markers; ++m) {
      if (m) p << ", ";
      p << "'" << run << ".csv' skip 1 using 1:($2==" << m << "?$" << col_true
        << ":NaN) with lines lw 2 lc " << m + 1 << " title 'true " << what << " " << m << "', '"
        << run << ".csv' skip 1 using 1:($2==" << m << "?$" << col_meas
        << ":NaN) with points pt 7 ps 0.3 lc " << m + 1 << " title 'measured " << m << "'";
    }
    return p.str();
  };
  const char* axes[3] = {"x", "y", "z"};
  g << "set output '" << run << "_position.png'\nset multiplot layout 3,1 title '" << run
    << ": position, true (lines) and measured (points)'\n";
  for (int a = 0; a < 3; ++a) {
    g << "set ylabel '" << axes[a] << " (mm)'\n"
      << (a == 2 ? "set xlabel 'time (s)'\n" : "unset xlabel\n") << "plot "
      << per_marker(3 + a, 6 + a, axes[a]) << "\n";
  }
  g << "unset multiplot\n";
  g << "set output '" << run << "_velocity.png'\nset multiplot layout 3,1 title '" << run
    << ": velocity, true (lines) and measured (points; the 3-D track filter)'\n";
  for (int a = 0; a < 3; ++a) {
    g << "set ylabel 'v" << axes[a] << " (mm/s)'\n"
      << (a == 2 ? "set xlabel 'time (s)'\n" : "unset xlabel\n") << "plot "
      << per_marker(9 + a, 12 + a, std::string("v") + axes[a]) << "\n";
  }
  g << "unset multiplot\n";
  g << "set output '" << run << "_error.png'\nset multiplot layout 2,1 title '" << run
    << ": error against the truth'\nunset xlabel\nset ylabel 'position error (mm)'\nplot ";
  for (int m = 0; m < markers; ++m) {
    g << (m ? ", " : "") << "'" << run << ".csv' skip 1 using 1:($2==" << m
      << "?$15:NaN) with lines lc " << m + 1 << " title 'marker " << m << "'";
  }
  g << "\nset xlabel 'time (s)'\nset ylabel 'velocity error (mm/s)'\nplot ";
  for (int m = 0; m < markers; ++m) {
    g << (m ? ", " : "") << "'" << run << ".csv' skip 1 using 1:($2==" << m
      << "?$16:NaN) with lines lc " << m + 1 << " title 'marker " << m << "'";
  }
  g << "\nunset multiplot\n";
  g << "set output '" << run << "_path.png'\nset title '" << run
    << ": path, true (lines) and measured (points)'\nset xlabel 'x (mm)'\nset ylabel 'y "
       "(mm)'\nset zlabel 'z (mm)'\nset view equal xyz\nsplot ";
  for (int m = 0; m < markers; ++m) {
    g << (m ? ", " : "") << "'" << run << ".csv' skip 1 using ($2==" << m
      << "?$3:NaN):4:5 with lines lw 2 lc " << m + 1 << " title 'true " << m << "', '" << run
      << ".csv' skip 1 using ($2==" << m << "?$6:NaN):7:8 with points pt 7 ps 0.3 lc " << m + 1
      << " title 'measured " << m << "'";
  }
  g << "\n";
  return g.str();
}

void Progress(std::ostream* out, size_t run, size_t runs, const std::string& name, int64_t frame,
              int64_t frames) {
  if (!out) return;
  const double done = (run + (frames > 0 ? static_cast<double>(frame) / frames : 0.0)) / runs;
  const int width = 30, filled = static_cast<int>(std::round(done * width));
  *out << "\r[" << std::string(filled, '#') << std::string(width - filled, '-') << "] "
       << static_cast<int>(std::round(done * 100)) << "%  run " << run + 1 << "/" << runs << " "
       << name << "  frame " << frame << "/" << frames << "   " << std::flush;
}

}  // namespace

nlohmann::json PaperTrackingReport::ToJson() const {
  nlohmann::json j = nlohmann::json::array();
  for (const PaperRunErrors& r : runs) {
    j.push_back({{"run", r.run},
                 {"markers", r.markers},
                 {"frames", r.frames},
                 {"coverage", r.coverage},
                 {"position_mean_mm", r.position_mean_mm},
                 {"position_sd_mm", r.position_sd_mm},
                 {"position_max_mm", r.position_max_mm},
                 {"velocity_mean_mm_per_s", r.velocity_mean_mm_per_s},
                 {"velocity_sd_mm_per_s", r.velocity_sd_mm_per_s},
                 {"velocity_max_mm_per_s", r.velocity_max_mm_per_s},
                 {"id_switches", r.id_switches}});
  }
  return {{"runs", j}};
}

// Table 1 three times: with the true rig, and with the rig calibrated from the rendered
// board images by Zhang and by Tsai, each put in the simulator's world by the floor board
// of frame 0.
std::vector<PaperAccuracyColumn> AccuracyColumns(const fs::path& dir, uint64_t seed) {
  std::vector<PaperAccuracyColumn> cols;
  Result<Scenario> board = LoadScenario("builtin:paper-board");
  const fs::path images = dir / "board";
  if (!board.ok()) return cols;
  const Status written = WriteSimulation(*board, images.string(), -1, seed);
  PaperAccuracyColumn papers;
  papers.calibration = "the papers' Table 1 (their rig)";
  auto fill = [&](PaperAccuracyColumn* c, const std::string& rig_path) {
    AccuracyOptions ao;
    ao.seed = seed;
    ao.rig_path = rig_path;
    Result<AccuracyReport> a = RunAccuracyExperiment(ao);
    if (!a.ok()) {
      c->error = a.status().message();
      return;
    }
    double s3 = 0, s2 = 0, p3 = 0, p2 = 0;
    int n3 = 0, n2 = 0, m3 = 0, m2 = 0;  // m: subsets the papers published
    for (const AccuracyRow& r : a->rows) {
      if (r.cameras.size() == 4) {
        c->mean4_mm = r.lm_mean_mm;
        c->max4_mm = r.lm_max_mm;
        papers.mean4_mm = r.paper_mean_mm;
        papers.max4_mm = r.paper_max_mm;
      } else if (r.cameras.size() == 3) {
        s3 += r.lm_mean_mm;
        ++n3;
        if (r.paper_mean_mm >= 0) p3 += r.paper_mean_mm, ++m3;
      } else if (r.cameras.size() == 2) {
        s2 += r.lm_mean_mm;
        ++n2;
        if (r.paper_mean_mm >= 0) p2 += r.paper_mean_mm, ++m2;
      }
    }
    c->mean3_mm = n3 ? s3 / n3 : 0;
    c->mean2_mm = n2 ? s2 / n2 : 0;
    papers.mean3_mm = m3 ? p3 / m3 : 0;
    papers.mean2_mm = m2 ? p2 / m2 : 0;
  };
  PaperAccuracyColumn truth;
  truth.calibration = "true rig";
  fill(&truth, "");
  cols.push_back(papers);
  cols.push_back(truth);
  for (BoardRigMethod m : {BoardRigMethod::kZhang, BoardRigMethod::kTsai}) {
    PaperAccuracyColumn c;
    c.calibration = m == BoardRigMethod::kZhang ? "Zhang" : "Tsai";
    if (!written.ok()) {
      c.error = written.message();
      cols.push_back(c);
      continue;
    }
    BoardRigOptions bo;
    bo.method = m;
    Result<BoardRig> rig = CalibrateRigFromBoardImages(images.string(), board->board, bo);
    if (!rig.ok()) {
      c.error = rig.status().message();
      cols.push_back(c);
      continue;
    }
    c.rms_px = rig->rms_px;
    const std::string path =
        (dir / ("rig_" + std::string(m == BoardRigMethod::kZhang ? "zhang" : "tsai") + ".yaml"))
            .string();
    if (Status s = WriteRig(path, rig->rig); !s.ok()) {
      c.error = s.message();
    } else {
      fill(&c, path);
    }
    cols.push_back(c);
  }
  std::error_code ec;
  fs::remove_all(images, ec);  // the images are the simulator's to remake
  return cols;
}

Result<PaperTrackingReport> RunPaperTrackingExperiment(const PaperTrackingOptions& o) {
  if (o.out_dir.empty()) return Status::InvalidArgument("experiment paper: --out is required");
  if (!(o.fps > 0 && o.fps <= 1000)) return Status::InvalidArgument("fps: must be in (0, 1000]");
  if (!fs::exists(o.gnuplot)) {
    return Status::NotFound(o.gnuplot +
                            " not found: the plots need gnuplot (Debian's gnuplot-nox; "
                            "scripts/install-deps installs it)");
  }
  std::vector<std::string> runs = o.runs;
  if (runs.empty()) {
    for (const PaperFigure& f : kFigures) runs.push_back(f.run);
  }
  for (const std::string& r : runs) {
    if (std::none_of(std::begin(kFigures), std::end(kFigures),
                     [&](const PaperFigure& f) { return r == f.run; })) {
      return Status::InvalidArgument("experiment paper: no run '" + r + "' (paper-<motion>-<1|3>)");
    }
  }
  std::error_code ec;
  fs::create_directories(o.out_dir, ec);
  if (ec) return Status::IoError(o.out_dir + ": " + ec.message());

  PaperTrackingReport report;
  std::ostringstream md;
  md << "# The papers' tracking experiments\n\n"
     << "Each run: the papers' rig (four 640x480 cameras, 8 mm lenses, 1.2 m away, simulated "
        "images with noise), the motion the papers programmed into the PA10 arm, "
     << o.fps
     << " frame sets/s as the papers captured, tracked by the whole pipeline "
        "(detection, 2-D tracking, correspondence, triangulation, 3-D tracks). Measured "
        "position: the triangulated point (tracks.csv); measured velocity: the 3-D track's "
        "filter (causal, what a live run outputs). The truth is the simulator's.\n\n"
     << "The papers show these runs as plots only (measured against commanded position), "
        "with no error figures; they call the result \"acceptable accuracy in both position "
        "and velocity\".\n\n";
  std::ostringstream table;
  table << "| run | papers' figure | markers | frames | coverage | position mean (mm) | sd | max | "
           "velocity mean (mm/s) | sd | max | ID switches |\n"
        << "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  std::ostringstream csv;
  csv << "run,markers,frames,coverage,position_mean_mm,position_sd_mm,position_max_mm,"
         "velocity_mean_mm_per_s,velocity_sd_mm_per_s,velocity_max_mm_per_s,id_switches\n";
  std::ostringstream sections;

  for (size_t ri = 0; ri < runs.size(); ++ri) {
    const std::string& run = runs[ri];
    Result<Scenario> scenario = LoadScenario("builtin:" + run);
    if (!scenario.ok()) return scenario.status();
    scenario->fps = o.fps;
    int64_t frames = scenario->NumFrames();
    if (o.max_frames >= 0) frames = std::min(frames, o.max_frames);
    TrackerOptions options;
    options.camera.sphere_radius_mm = scenario->bodies.front().radius_mm;
    Tracker tracker(scenario->rig, options);
    Result<std::unique_ptr<SimSource>> source =
        SimSource::Create(std::make_shared<Scenario>(*scenario), {}, o.seed);
    if (!source.ok()) return source.status();
    std::vector<Sample> samples;
    std::map<int, int64_t> last_id;
    PaperRunErrors e;
    e.run = run;
    Stat pos, vel;
    int64_t truth_n = 0, matched = 0;
    for (int64_t k = 0; k < frames; ++k) {
      if (k % 20 == 0) Progress(o.progress, ri, runs.size(), run, k, frames);
      const std::vector<CapturedFrame> captured = (*source)->Capture(k);
      const double t = scenario->FrameTime(static_cast<int>(k));
      const std::vector<Marker3d> markers = tracker.ProcessFrames(captured, k, t);
      const SimFrame truth = scenario->Frame(static_cast<int>(k));
      e.markers = static_cast<int>(truth.spheres.size());
      for (size_t m = 0; m < truth.spheres.size(); ++m) {
        const SphereInstance& s = truth.spheres[m];
        Sample x;
        x.t = t;
        x.marker = static_cast<int>(m);
        x.true_p = s.center_in_world;
        x.true_v = s.velocity_mm_per_s;
        const Marker3d* best = nullptr;
        double best_d = 20.0;  // mm: farther is not this sphere
        for (const Marker3d& mk : markers) {
          if (mk.predicted) continue;
          const double d = (mk.p_in_world - s.center_in_world).norm();
          if (d < best_d) {
            best_d = d;
            best = &mk;
          }
        }
        ++truth_n;
        if (best) {
          x.measured = true;
          x.p = best->p_in_world;
          x.v = best->velocity_mm_per_s;
          ++matched;
          pos.Add(best_d);
          // The filter's first frames have no velocity yet: its velocity counts once the
          // track has seen three frame sets (constant acceleration needs them).
          if (k >= 3) vel.Add((x.v - x.true_v).norm());
          auto it = last_id.find(static_cast<int>(m));
          if (it != last_id.end() && it->second != best->id.value) ++e.id_switches;
          last_id[static_cast<int>(m)] = best->id.value;
        }
        samples.push_back(x);
      }
    }
    Progress(o.progress, ri, runs.size(), run, frames, frames);
    e.frames = frames;
    e.coverage = truth_n ? static_cast<double>(matched) / truth_n : 0;
    e.position_mean_mm = pos.Mean();
    e.position_sd_mm = pos.Sd();
    e.position_max_mm = pos.max;
    e.velocity_mean_mm_per_s = vel.Mean();
    e.velocity_sd_mm_per_s = vel.Sd();
    e.velocity_max_mm_per_s = vel.max;
    report.runs.push_back(e);

    std::ostringstream data;
    data.precision(10);
    data << "time_s,marker,true_x_mm,true_y_mm,true_z_mm,x_mm,y_mm,z_mm,true_vx_mm_per_s,"
            "true_vy_mm_per_s,true_vz_mm_per_s,vx_mm_per_s,vy_mm_per_s,vz_mm_per_s,"
            "position_error_mm,velocity_error_mm_per_s\n";
    for (const Sample& s : samples) {
      data << s.t << "," << s.marker << "," << s.true_p.x() << "," << s.true_p.y() << ","
           << s.true_p.z() << ",";
      if (s.measured) {
        data << s.p.x() << "," << s.p.y() << "," << s.p.z() << ",";
      } else {
        data << "NaN,NaN,NaN,";
      }
      data << s.true_v.x() << "," << s.true_v.y() << "," << s.true_v.z() << ",";
      if (s.measured) {
        data << s.v.x() << "," << s.v.y() << "," << s.v.z() << "," << (s.p - s.true_p).norm() << ","
             << (s.v - s.true_v).norm() << "\n";
      } else {
        data << "NaN,NaN,NaN,NaN,NaN\n";
      }
    }
    const fs::path dir(o.out_dir);
    if (Status s = WriteTextFileAtomically((dir / (run + ".csv")).string(), data.str()); !s.ok())
      return s;
    const std::string script = (dir / (run + ".gp")).string();
    if (Status s = WriteTextFileAtomically(script, GnuplotScript(run, e.markers)); !s.ok())
      return s;
    // gnuplot resolves the data and output names against its working directory: run it
    // in the report's folder through a shell-free `cd` (its own chdir command).
    const std::string wrapper = (dir / (run + ".run.gp")).string();
    if (Status s = WriteTextFileAtomically(
            wrapper, "cd '" + fs::absolute(dir).string() + "'\nload '" + run + ".gp'\n");
        !s.ok())
      return s;
    Result<ChildProcess> gp =
        ChildProcess::Spawn({o.gnuplot, wrapper}, (dir / (run + ".gnuplot.log")).string());
    if (!gp.ok()) return gp.status();
    if (int rc = gp->Wait(120); rc != 0) {
      return Status::Internal("gnuplot failed on " + script + " (exit " + std::to_string(rc) +
                              "; see " + run + ".gnuplot.log)");
    }
    fs::remove(wrapper, ec);
    fs::remove(dir / (run + ".gnuplot.log"), ec);
    for (const char* suffix : {"_path.png", "_position.png", "_velocity.png", "_error.png"}) {
      if (!fs::exists(dir / (run + suffix)) || fs::file_size(dir / (run + suffix)) == 0)
        return Status::IoError((dir / (run + suffix)).string() + ": gnuplot wrote nothing");
    }

    const char* figure = "";
    for (const PaperFigure& f : kFigures)
      if (run == f.run) figure = f.figures;
    table << "| " << run << " | " << figure << " | " << e.markers << " | " << e.frames << " | "
          << Fmt(e.coverage, 3) << " | " << Fmt(e.position_mean_mm) << " | "
          << Fmt(e.position_sd_mm) << " | " << Fmt(e.position_max_mm) << " | "
          << Fmt(e.velocity_mean_mm_per_s, 3) << " | " << Fmt(e.velocity_sd_mm_per_s, 3) << " | "
          << Fmt(e.velocity_max_mm_per_s, 3) << " | " << e.id_switches << " |\n";
    csv << run << "," << e.markers << "," << e.frames << "," << e.coverage << ","
        << e.position_mean_mm << "," << e.position_sd_mm << "," << e.position_max_mm << ","
        << e.velocity_mean_mm_per_s << "," << e.velocity_sd_mm_per_s << ","
        << e.velocity_max_mm_per_s << "," << e.id_switches << "\n";
    sections << "## " << run << "\n\n"
             << "The papers: " << figure << ".\n\n"
             << "Position error " << Fmt(e.position_mean_mm) << " mm mean, "
             << Fmt(e.position_max_mm) << " mm max; velocity error "
             << Fmt(e.velocity_mean_mm_per_s, 3) << " mm/s mean over " << e.frames
             << " frame sets.\n\n"
             << "![path](" << run << "_path.png)\n![position](" << run
             << "_position.png)\n![velocity](" << run << "_velocity.png)\n![error](" << run
             << "_error.png)\n\n";
  }
  if (o.progress) *o.progress << "\n";
  md << "## Errors\n\n" << table.str() << "\n(errors.csv has the same table.)\n\n";
  if (o.accuracy_table) {
    report.accuracy = AccuracyColumns(fs::path(o.out_dir), o.seed);
    md << "## Accuracy (Table 1) with the calibrated rig\n\n"
       << "The board's 49 inner corners in the 8 poses of `paper-board` (rendered images, "
          "corners found by the board detector), triangulated (LM) with all four cameras, "
          "every 3-camera and every 2-camera subset, against their true positions: with the "
          "simulator's true rig, and with the rig calibrated from the same rendered images "
          "as the papers did (Zhang: each camera by Zhang's method, then every camera and "
          "board pose adjusted together; Tsai: each camera by Tsai's method over its 8 "
          "views, placed by its own view of frame 0), each moved into the simulator's world "
          "by the world step (the board of frame 0 lying on the floor, its corners aligned; "
          "docs/calibration.md). The 3- and 2-camera columns are the means over the subsets "
          "(report.md of `ocelli experiment accuracy` has every subset; the papers published 5 "
          "of the 6 pairs).\n\n"
       << "| calibration | reprojection RMS (px) | 4 cameras mean (mm) | 4 cameras max (mm) | "
          "3 cameras mean (mm) | 2 cameras mean (mm) |\n|---|---|---|---|---|---|\n";
    for (const PaperAccuracyColumn& c : report.accuracy) {
      if (!c.error.empty()) {
        md << "| " << c.calibration << " | failed: " << c.error << " | | | | |\n";
        continue;
      }
      md << "| " << c.calibration << " | " << (c.rms_px > 0 ? Fmt(c.rms_px, 4) : "—") << " | "
         << Fmt(c.mean4_mm, 4) << " | " << Fmt(c.max4_mm, 4) << " | " << Fmt(c.mean3_mm, 4) << " | "
         << Fmt(c.mean2_mm, 4) << " |\n";
    }
    md << "\n(The calibrated rigs are rig_zhang.yaml and rig_tsai.yaml beside this report.)\n\n";
  }
  md << sections.str();
  const fs::path dir(o.out_dir);
  if (Status s = WriteTextFileAtomically((dir / "errors.csv").string(), csv.str()); !s.ok())
    return s;
  if (Status s = WriteTextFileAtomically((dir / "report.md").string(), md.str()); !s.ok()) return s;
  return report;
}

}  // namespace ocelli
