// The `ocelli` command is a thin dispatcher: each subcommand lives in its own
// <name>_command.cc in this folder, registers itself with OCELLI_REGISTER_COMMAND and
// calls into the libraries, where the work is.
//
//   int RunFoo();                                // returns the exit code
//   std::function<int()> SetupFoo(CLI::App* app) { app->add_option(...); return [..]{...}; }
//   OCELLI_REGISTER_COMMAND("foo", "one line of help", SetupFoo);
//
// Exit codes: 0 success, 1 the work failed, 2 bad input (flags, files).
#pragma once

#include <CLI/CLI.hpp>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

namespace ocelli {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitBadInput = 2;

// A flag's number must be finite and in [lo, hi] (`lo_open`: > lo). CLI11's own range
// checks let NaN through ("nan" compares false either way), so every real-valued flag a
// run depends on goes through this; the error names the flag (exit 2).
inline CLI::Validator FiniteIn(double lo, double hi, bool lo_open = false) {
  return CLI::Validator(
      [=](std::string& in) -> std::string {
        double v = 0;
        try {
          size_t used = 0;
          v = std::stod(in, &used);
          if (used != in.size()) return "'" + in + "' is not a number";
        } catch (const std::exception&) {
          return "'" + in + "' is not a number";
        }
        if (!std::isfinite(v) || v < lo || v > hi || (lo_open && v == lo)) {
          return "'" + in + "' is outside " + std::string(lo_open ? "(" : "[") +
                 std::to_string(lo) + ", " + std::to_string(hi) + "]";
        }
        return "";
      },
      "FINITE");
}

using CommandSetup = std::function<std::function<int()>(CLI::App*)>;

struct CommandEntry {
  std::string name;
  std::string description;
  CommandSetup setup;
};

std::vector<CommandEntry>& CommandRegistry();

struct CommandRegistrar {
  CommandRegistrar(std::string name, std::string description, CommandSetup setup) {
    CommandRegistry().push_back({std::move(name), std::move(description), std::move(setup)});
  }
};

}  // namespace ocelli

#define OCELLI_CONCAT_INNER(a, b) a##b
#define OCELLI_CONCAT(a, b) OCELLI_CONCAT_INNER(a, b)
#define OCELLI_REGISTER_COMMAND(name, description, setup)                                       \
  static ::ocelli::CommandRegistrar OCELLI_CONCAT(ocelli_command_, __LINE__)(name, description, \
                                                                             setup)
