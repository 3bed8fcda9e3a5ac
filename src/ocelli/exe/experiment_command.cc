// `ocelli experiment accuracy|paper --out DIR`: the papers' experiments as reports.
#include <iostream>

#include "ocelli/exe/command.h"
#include "ocelli/experiment/accuracy.h"
#include "ocelli/experiment/paper_tracking.h"

namespace ocelli {
namespace {

std::function<int()> SetupExperiment(CLI::App* app) {
  auto opts = std::make_shared<AccuracyOptions>();
  auto json = std::make_shared<bool>(false);
  CLI::App* acc =
      app->add_subcommand("accuracy", "the papers' Table 1: board corners, camera subsets");
  acc->add_option("--out", opts->out_dir, "report folder (report.md, accuracy.csv, accuracy.png)")
      ->required();
  acc->add_option("--scenario", opts->scenario, "board scenario");
  acc->add_option("--rig", opts->rig_path, "calibrated rig to use instead of the true one");
  acc->add_option("--seed", opts->seed, "image noise seed");
  acc->add_flag("--json", *json, "print the table as JSON");
  auto paper = std::make_shared<PaperTrackingOptions>();
  CLI::App* pap = app->add_subcommand(
      "paper", "the papers' tracking runs: plots of measured against true, the error table");
  pap->add_option("--out", paper->out_dir, "report folder (report.md, errors.csv, plots)")
      ->required();
  pap->add_option("--runs", paper->runs, "only these runs (paper-<motion>-<1|3>; default: all 14)")
      ->delimiter(',');
  pap->add_option("--fps", paper->fps, "frame sets per second (the papers': 12)")
      ->check(FiniteIn(0, 1000, true))
      ->capture_default_str();
  pap->add_option("--frames", paper->max_frames, "at most this many frame sets per run")
      ->check(CLI::Range(int64_t{1}, int64_t{10'000'000}));
  pap->add_option("--seed", paper->seed, "image noise seed");
  pap->add_flag("--json", *json, "print the error table as JSON");
  pap->add_flag("!--no-accuracy", paper->accuracy_table,
                "leave out the accuracy table (true rig, and rigs calibrated by Zhang and Tsai)");
  app->require_subcommand(1);
  return [=]() {
    if (acc->parsed()) {
      auto rep = RunAccuracyExperiment(*opts);
      if (!rep.ok()) {
        std::cerr << "ocelli experiment accuracy: " << rep.status().message() << "\n";
        return rep.status().code() == StatusCode::kIoError ? kExitFailure : kExitBadInput;
      }
      if (*json) {
        std::cout << rep->ToJson().dump() << "\n";
      } else {
        std::cout << "wrote " << opts->out_dir << "/report.md\n";
      }
      return kExitOk;
    }
    if (pap->parsed()) {
      if (!*json) paper->progress = &std::cerr;
      auto rep = RunPaperTrackingExperiment(*paper);
      if (!rep.ok()) {
        std::cerr << "ocelli experiment paper: " << rep.status().message() << "\n";
        return rep.status().code() == StatusCode::kInvalidArgument ? kExitBadInput : kExitFailure;
      }
      if (*json) {
        std::cout << rep->ToJson().dump() << "\n";
      } else {
        std::cout << "wrote " << paper->out_dir << "/report.md\n";
      }
      return kExitOk;
    }
    return kExitBadInput;
  };
}

OCELLI_REGISTER_COMMAND("experiment", "the papers' experiments as reports", SetupExperiment);

}  // namespace
}  // namespace ocelli
