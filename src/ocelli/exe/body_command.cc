// `ocelli body define (--from tracks.csv --frame N --markers 3,5,7,9 --name NAME |
// --from-scenario builtin:NAME) --out bodies.yaml [--tolerance MM] [--replace]`: adds a
// rigid body's design to a bodies file (app/body_define.h), refusing ambiguous designs
// with the reason (docs/bodies.md).
#include <iostream>

#include "ocelli/app/body_define.h"
#include "ocelli/exe/command.h"

namespace ocelli {
namespace {

std::function<int()> SetupBody(CLI::App* app) {
  auto o = std::make_shared<BodyDefineOptions>();
  CLI::App* define = app->add_subcommand(
      "define", "add a rigid body (its markers in one frame of a recording) to a bodies file");
  define->add_option("--from", o->from_tracks, "tracks.csv of a recording");
  define->add_option("--frame", o->frame, "the frame of --from");
  define->add_option("--markers", o->markers, "the body's marker ids in that frame, e.g. 3,5,7,9")
      ->delimiter(',');
  define->add_option("--name", o->name, "the body's name (letters, digits, - _ .)");
  define->add_option("--from-scenario", o->from_scenario,
                     "or every named body of a scenario: builtin:NAME | FILE");
  define->add_option("--tolerance", o->tolerance_mm, "how well the positions are known, mm")
      ->check(FiniteIn(0, 1e3, true))
      ->capture_default_str();
  define->add_option("--out", o->out, "bodies.yaml (created, or appended to)")->required();
  define->add_flag("--replace", o->replace, "replace a body of the same name");
  app->require_subcommand(1);
  return [=]() {
    if (o->from_scenario.empty() &&
        (o->from_tracks.empty() || o->frame < 0 || o->markers.empty())) {
      std::cerr << "ocelli body define: give --from tracks.csv --frame N --markers A,B,C[,...] "
                   "--name NAME, or --from-scenario SPEC\n";
      return kExitBadInput;
    }
    auto bodies = DefineBodies(*o);
    if (!bodies.ok()) {
      std::cerr << "ocelli body define: " << bodies.status().message() << "\n";
      return bodies.status().code() == StatusCode::kIoError ? kExitFailure : kExitBadInput;
    }
    std::cout << "wrote " << o->out << ": " << bodies->size() << " bodies\n";
    return kExitOk;
  };
}

OCELLI_REGISTER_COMMAND("body", "rigid bodies: define a body's design", SetupBody);

}  // namespace
}  // namespace ocelli
