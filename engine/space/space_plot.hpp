// A picture of a configuration space like the paper's Figure 2b: real
// samples projected onto the first principal axes, with the basis states and
// the manifolds L_ij drawn over them. Two views when the space has three or
// more axes (PC1-PC2 and PC1-PC3). PNG (OpenCV drawing) or SVG, by the
// file's extension.
#pragma once

#include <string>
#include <vector>

#include "engine/space/configuration_space.hpp"

namespace handcap::space {

struct SpacePlotData {
  std::vector<ConfigVector> points;      // samples in the space
  std::vector<int> group;                // per point, index into group_names (colour)
  std::vector<std::string> group_names;  // legend
  std::string title;
};

struct SpacePlotOptions {
  int width = 1100;   // whole picture, pixels (SVG: user units)
  int height = 560;
};

// Throws OutputError when the file cannot be written, std::invalid_argument
// for an extension other than .png / .svg.
void write_space_plot(const std::string& path, const ConfigurationSpace& space, const SpacePlotData& data,
                      const SpacePlotOptions& options = {});

}  // namespace handcap::space
