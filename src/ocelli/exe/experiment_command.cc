// `ocelli experiment accuracy --out DIR`: the papers' experiments as reports.
#include <iostream>

#include "ocelli/exe/command.h"
#include "ocelli/experiment/accuracy.h"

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
    return kExitBadInput;
  };
}

OCELLI_REGISTER_COMMAND("experiment", "the papers' experiments as reports", SetupExperiment);

}  // namespace
}  // namespace ocelli
