#include "tests/support/test_support.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <chrono>
#include <sstream>
#include <stdexcept>

#include <csignal>
#include <thread>

#include <spawn.h>
#include <sys/wait.h>
#include <fcntl.h>
#include <unistd.h>

#include "engine/model/hand_model.hpp"
#include "engine/synth/synth.hpp"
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

std::string make_sequence(const TempDir& dir, int frames, int width, int height) {
  synth::SynthOptions so;
  so.motion.frames = frames;
  so.motion.seed = 1;
  so.motion.width = width;
  so.motion.height = height;
  const std::string seq = dir.file("seq");
  synth::write_sequence(seq, default_hand_model(), so);
  return seq;
}

const char* handcap_binary() { return HANDCAP_BINARY; }

long long partial_output_size(const std::string& target) {
  namespace fs = std::filesystem;
  const fs::path t(target);
  const std::string prefix = "." + t.stem().string() + ".handcap-";
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(t.has_parent_path() ? t.parent_path() : fs::path("."), ec)) {
    const std::string name = e.path().filename().string();
    if (name.compare(0, prefix.size(), prefix) == 0) {
      const auto size = e.file_size(ec);
      return ec ? -1 : static_cast<long long>(size);
    }
  }
  return -1;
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

RunningHandcap::RunningHandcap(const std::vector<std::string>& args, const std::string& stdout_path,
                               const std::string& stderr_path) {
  std::vector<std::string> storage{HANDCAP_BINARY};
  storage.insert(storage.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : storage) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 1, stdout_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, 2, stderr_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = -1;
  // HANDCAP_BINARY may be a shell wrapper (cross builds): posix_spawn runs it like exec.
  if (::posix_spawn(&pid, storage[0].c_str(), &actions, nullptr, argv.data(), environ) != 0) pid = -1;
  posix_spawn_file_actions_destroy(&actions);
  pid_ = pid;
}

RunningHandcap::~RunningHandcap() {
  if (pid_ > 0 && status_ < 0) {
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
  }
}

void RunningHandcap::signal(int sig) const {
  if (pid_ > 0 && status_ < 0) ::kill(pid_, sig);
}

int RunningHandcap::wait(double seconds) {
  if (pid_ <= 0) return -1;
  if (status_ < 0) {
    int st = 0;
    const bool done = wait_until([&] { return ::waitpid(pid_, &st, WNOHANG) == pid_; }, seconds);
    if (!done) return -1;
    status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  }
  return status_;
}

bool wait_until(const std::function<bool()>& pred, double seconds) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  for (;;) {
    if (pred()) return true;
    if (std::chrono::steady_clock::now() >= deadline) return pred();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

}  // namespace handcap::test
