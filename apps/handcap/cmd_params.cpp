// handcap params: the tracker's tunable parameters and their defaults.
#include <cstdio>

#include "apps/handcap/command.hpp"
#include "engine/tracker/tracker_params.hpp"

namespace handcap::app {
namespace {

const RegisterCommand reg(
    "params", "List the tracker parameters that --param NAME=VALUE can set",
    [](CLI::App&) -> RunFn {
      return [] {
        for (const auto& p : list_tracker_params(TrackerParams{}))
          std::printf("%-20s %12g  %s\n", p.name.c_str(), p.value, p.help.c_str());
        return 0;
      };
    },
    95);

}  // namespace
}  // namespace handcap::app
