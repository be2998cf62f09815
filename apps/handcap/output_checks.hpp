// The outputs of a command checked against its inputs and each other before
// anything is opened for writing: an output that resolves to an input (a
// frame, the hand model, the init CSV, sequence.json) or to another output
// would destroy it, so it is a usage error (exit 2) naming both options.
#pragma once

#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "platform/files/output_file.hpp"
#include "platform/sources/frame_source.hpp"

namespace handcap::app {

struct NamedPath {
  std::string option;  // "--out", "init CSV"
  std::string path;    // empty or "-": not a file, skipped
};

// Throws CLI::ValidationError ("--out: est.csv is the same file as --init").
inline void check_outputs(const std::vector<NamedPath>& outputs, const std::vector<NamedPath>& inputs,
                          const platform::FrameSource* frames = nullptr) {
  for (size_t i = 0; i < outputs.size(); ++i) {
    const NamedPath& out = outputs[i];
    if (out.path.empty() || out.path == "-") continue;
    for (const NamedPath& in : inputs)
      if (platform::same_file(out.path, in.path))
        throw CLI::ValidationError(out.option, out.path + " is the same file as the " + in.option + "; it would be overwritten");
    if (frames && frames->reads_file(out.path))
      throw CLI::ValidationError(out.option, out.path + " is one of the input frames; it would be overwritten");
    for (size_t j = 0; j < i; ++j)
      if (platform::same_file(out.path, outputs[j].path))
        throw CLI::ValidationError(out.option, out.path + " is also the " + outputs[j].option + " output");
  }
}

}  // namespace handcap::app
