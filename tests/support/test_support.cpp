#include "tests/support/test_support.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <sys/wait.h>
#include <unistd.h>

#include "platform/video/video_io.hpp"

namespace handcap::test {

namespace {
// The test binary lives in tests/, the video plug-in next to handcap: point
// the loader at the build's plug-in before any test runs (HANDCAP_VIDEO_PLUGIN
// in the environment still wins, as for the program).
[[maybe_unused]] const bool kVideoPluginPathSet = [] {
  platform::video::set_video_plugin_path(HANDCAP_VIDEO_PLUGIN_PATH);
  return true;
}();
}  // namespace

TempDir::TempDir() {
  std::string templ = (std::filesystem::temp_directory_path() / "handcap-test-XXXXXX").string();
  if (!::mkdtemp(templ.data())) throw std::runtime_error("mkdtemp failed");
  path_ = templ;
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

void write_file(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int run_handcap(const std::string& args, std::string* out, std::string* err) {
  TempDir tmp;
  const std::string cmd = std::string("'") + HANDCAP_BINARY + "' " + args + " >'" + tmp.file("out") + "' 2>'" +
                          tmp.file("err") + "'";
  const int status = std::system(cmd.c_str());
  if (out) *out = read_file(tmp.file("out"));
  if (err) *err = read_file(tmp.file("err"));
  if (status == -1) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

}  // namespace handcap::test
