// The tracker's configuration file (docs/tracker-config.md): every option of detection,
// 2-D tracking, correspondence, reconstruction and 3-D tracking as one YAML mapping, the
// units in the key names. `ocelli track --config FILE` reads it, the main's and the
// nodes' config files take the same mapping (or a path to such a file) under `tracker:`,
// and `ocelli track --print-config` writes it.
//
// One table of keys (tracker_config.cc) serves reading and printing, so a key that is
// printed is a key that is read, with the same name and the same range check. Absent keys
// keep their value; unknown keys and values out of range are errors naming the file, the
// line and the key path.
#pragma once

#include <yaml-cpp/yaml.h>

#include <string>

#include "ocelli/io/yaml_reader.h"
#include "ocelli/pipeline/tracker.h"
#include "ocelli/util/status.h"

namespace ocelli {

// Reads the tracker mapping `map` (key paths start with `path`, "" at the top of a file,
// "tracker." in a cluster config) over *options: keys present replace the values there.
// A scalar `map` is a path to a tracker file (relative to r's file), read the same way.
// Errors go to r (file:line: key: what). Cross-field checks (TrackerOptions::Validate)
// are run too, their failure named after `path`.
void ReadTrackerOptions(YamlReader& r, const YAML::Node& map, const std::string& path,
                        TrackerOptions* options);

// A whole tracker file over *options (usually the built-in defaults).
Status ReadTrackerConfigFile(const std::string& file, TrackerOptions* options);

// The same from a text (the control app's editor, a node's CONTROL): `name` starts the
// errors ("tracker settings:3: tracking_3d.max_coast_s: ...").
Status ReadTrackerYaml(const std::string& text, const std::string& name, TrackerOptions* options);

// TrackerConfigYaml without its comments and blank lines: every key, compact (what a
// CONTROL message carries to the nodes).
std::string CompactTrackerConfigYaml(const TrackerOptions& options);

// The file that ReadTrackerConfigFile reads back to `options`: every key, with its
// meaning and unit as a comment. Numbers are printed in the shortest form that reads back
// to the same double.
std::string TrackerConfigYaml(const TrackerOptions& options);

}  // namespace ocelli
