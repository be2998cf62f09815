// Subcommands of the `handcap` program register themselves here: each
// cmd_*.cpp adds its options to a CLI11 subcommand and returns the function
// that runs it. Commands throw InputError / DeviceError / OutputError for the
// app boundary (main.cpp) to turn into the documented exit codes.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace handcap::app {

using RunFn = std::function<int()>;
using SetupFn = std::function<RunFn(CLI::App&)>;

struct CommandInfo {
  std::string name;
  std::string help;
  SetupFn setup;
  int order = 100;  // position in --help
};

std::vector<CommandInfo>& command_registry();

struct RegisterCommand {
  RegisterCommand(std::string name, std::string help, SetupFn setup, int order = 100) {
    command_registry().push_back({std::move(name), std::move(help), std::move(setup), order});
  }
};

}  // namespace handcap::app
