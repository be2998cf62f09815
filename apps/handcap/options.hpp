// Small parsers shared by the subcommands' options.
#pragma once

#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>

namespace handcap::app {

// "640x480" -> width, height; throws CLI::ValidationError (exit code 2).
inline void parse_size(const std::string& text, int& width, int& height) {
  char x = 0;
  int w = 0, h = 0;
  char tail = 0;
  if (std::sscanf(text.c_str(), "%d%c%d%c", &w, &x, &h, &tail) != 3 || (x != 'x' && x != 'X') || w < 16 || h < 16 ||
      w > 8192 || h > 8192)
    throw CLI::ValidationError("--size", "expected WxH between 16x16 and 8192x8192, got \"" + text + "\"");
  width = w;
  height = h;
}

}  // namespace handcap::app
