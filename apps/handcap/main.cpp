// handcap: the command-line program. A thin main: parse, dispatch to the
// subcommand, map errors to exit codes (README "Exit codes").
#include <algorithm>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <exception>

#include <opencv2/core/utils/logger.hpp>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "apps/handcap/command.hpp"
#include "platform/errors.hpp"

namespace handcap::app {
std::vector<CommandInfo>& command_registry() {
  static std::vector<CommandInfo> registry;
  return registry;
}
}  // namespace handcap::app

int main(int argc, char** argv) {
  using namespace handcap;
  // A reader that goes away (`handcap track --out - | head -1`) is an output
  // error, exit 5: writes fail with EPIPE instead of the signal killing the
  // program. SIGXFSZ likewise: a file over the size limit fails with EFBIG.
  std::signal(SIGPIPE, SIG_IGN);
  std::signal(SIGXFSZ, SIG_IGN);
  // Messages go to stderr; stdout is for data.
  auto logger = spdlog::stderr_color_mt("handcap");
  logger->set_pattern("%^%l%$: %v");
  spdlog::set_default_logger(logger);

  CLI::App app{"handcap: capture 3-D hand pose and finger joint angles from a single camera\n"
               "(Lin, Wu & Huang, \"Capturing Human Hand Motion in Image Sequences\")"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("handcap 0.1.0"));
  bool verbose = false, quiet = false;
  app.add_flag("-v,--verbose", verbose, "More messages on stderr");
  app.add_flag("-q,--quiet", quiet, "Only errors on stderr");
  app.footer("Exit codes: 0 ok, 1 internal error, 2 usage, 3 bad input file, 4 device error,\n"
             "5 output error (also a closed pipe), 130 interrupted (SIGINT/SIGTERM/SIGHUP, output\n"
             "flushed; a second signal exits at once, leaving the old output files as they were).");

  auto& registry = app::command_registry();
  std::stable_sort(registry.begin(), registry.end(), [](const auto& a, const auto& b) { return a.order < b.order; });
  std::vector<std::pair<CLI::App*, app::RunFn>> commands;
  for (const auto& cmd : registry) {
    CLI::App* sub = app.add_subcommand(cmd.name, cmd.help);
    commands.emplace_back(sub, cmd.setup(*sub));
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return exit_code::kUsage;
  }
  spdlog::set_level(quiet ? spdlog::level::err : verbose ? spdlog::level::debug : spdlog::level::info);
  // -q reaches the libraries that print for themselves (OpenCV's videoio and
  // its FFMPEG and GStreamer backends, loaded later with the video plug-in);
  // a variable the user set wins.
  if (quiet) {
    // OpenCV's core is loaded with the program and has read its variables
    // already: its logger is set directly.
    if (!std::getenv("OPENCV_LOG_LEVEL")) cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_ERROR);
    ::setenv("OPENCV_FFMPEG_LOGLEVEL", "16", 0);  // AV_LOG_ERROR
    ::setenv("GST_DEBUG", "0", 0);
  }

  for (auto& [sub, run] : commands) {
    if (!sub->parsed()) continue;
    try {
      return run();
    } catch (const InputError& e) {
      spdlog::error("{}", e.what());
      return exit_code::kInput;
    } catch (const DeviceError& e) {
      spdlog::error("{}", e.what());
      return exit_code::kDevice;
    } catch (const OutputError& e) {
      spdlog::error("{}", e.what());
      return exit_code::kOutput;
    } catch (const CLI::Error& e) {
      spdlog::error("{}", e.what());
      return exit_code::kUsage;
    } catch (const std::exception& e) {
      spdlog::error("internal error: {}", e.what());
      return exit_code::kFailure;
    }
  }
  return exit_code::kUsage;
}
