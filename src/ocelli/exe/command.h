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
#include <functional>
#include <string>
#include <vector>

namespace ocelli {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitBadInput = 2;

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
