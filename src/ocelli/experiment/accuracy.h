// The papers' accuracy experiment (Bamrungthai & Sangveraphunsiri, section 7, Table 1): the 7x7
// inner corners of the calibration board, seen by four cameras, reconstructed with all cameras,
// every 3-camera subset and every 2-camera subset ("simulation for occlusion has been done by
// disabling some cameras"), and the error against the known corner positions.
//
// Here the board is the simulator's `paper-board` scenario (rendered images, noise
// included); corners come from our board detector (calib/board_detector.h) and the
// triangulation from recon (linear least squares = the papers' method, and LM).
// The calibration used is reported in the result: the simulator's rig by default, or a
// rig file (e.g. one made by `ocelli calibrate rig` from the same images).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "ocelli/camera/rig.h"
#include "ocelli/util/status.h"

namespace ocelli {

struct AccuracyOptions {
  std::string scenario = "builtin:paper-board";
  std::string rig_path;  // empty: the scenario's (true) rig
  uint64_t seed = 1;
  std::string out_dir;  // report.md, accuracy.csv, accuracy.png
};

struct AccuracyRow {
  std::vector<int> cameras;  // camera ids used
  int corners = 0;           // corners reconstructed (detected in >= 2 of the cameras)
  double dlt_mean_mm = 0, dlt_std_mm = 0, dlt_max_mm = 0;
  double lm_mean_mm = 0, lm_std_mm = 0, lm_max_mm = 0;
  // The papers' figures for the same number of cameras / subset where published
  // (negative: not published).
  double paper_mean_mm = -1, paper_std_mm = -1, paper_max_mm = -1;
};

struct AccuracyReport {
  std::vector<AccuracyRow> rows;
  int board_poses = 0;
  int images_with_board = 0;
  int images = 0;
  std::string calibration;  // what calibration was used
  nlohmann::json ToJson() const;
};

Result<AccuracyReport> RunAccuracyExperiment(const AccuracyOptions& options);

}  // namespace ocelli
