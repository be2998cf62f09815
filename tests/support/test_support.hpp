// Helpers shared by the unit tests: temporary folders, the built program.
#pragma once

#include <cstdlib>
#include <functional>
#include <string>
#include <vector>

namespace handcap::test {

// A fresh folder under the system temp dir, removed by the destructor.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }
  std::string file(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

void write_file(const std::string& path, const std::string& text);
std::string read_file(const std::string& path);

// A synthetic sequence folder (formats.md section 4) in `dir`/seq: seed 1,
// `frames` frames of width x height; returns its path.
std::string make_sequence(const TempDir& dir, int frames, int width = 320, int height = 240);

// `s` in single quotes for a shell command line (s holds no quote).
inline std::string quoted(const std::string& s) { return "'" + s + "'"; }

// The handcap binary's path, for commands a test builds itself.
const char* handcap_binary();

// Size of the temporary file a running handcap writes `target` under
// (platform/files/output_file.hpp: ".STEM.handcap-PID.EXT" beside it);
// -1 when there is none.
long long partial_output_size(const std::string& target);

// Runs the handcap binary with arguments (shell-quoted by the caller); returns
// the exit status and fills stdout/stderr when the pointers are non-null.
int run_handcap(const std::string& args, std::string* out = nullptr, std::string* err = nullptr);

// The handcap binary started in the background (posix_spawn, no shell), its
// stdout and stderr going to files, for tests that signal a running program.
class RunningHandcap {
 public:
  // `args` one per element, without the program name.
  RunningHandcap(const std::vector<std::string>& args, const std::string& stdout_path, const std::string& stderr_path);
  ~RunningHandcap();  // kills (SIGKILL) and reaps a program still running
  RunningHandcap(const RunningHandcap&) = delete;
  RunningHandcap& operator=(const RunningHandcap&) = delete;

  bool started() const { return pid_ > 0; }
  void signal(int sig) const;
  // Exit code (128 + signal when killed by one), or -1 when it is still
  // running after `seconds`: a guard against hangs, not a speed check.
  int wait(double seconds);

 private:
  int pid_ = -1;
  int status_ = -1;
};

// Sets an environment variable for the scope (a program started meanwhile
// inherits it); the destructor restores the old value or unsets it.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const std::string& value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old, had_ = true;
    ::setenv(name, value.c_str(), 1);
  }
  ~ScopedEnv() {
    if (had_) {
      ::setenv(name_, old_.c_str(), 1);
    } else {
      ::unsetenv(name_);
    }
  }
  ScopedEnv(const ScopedEnv&) = delete;
  ScopedEnv& operator=(const ScopedEnv&) = delete;

 private:
  const char* name_;
  std::string old_;
  bool had_ = false;
};

// Polls until `pred` holds or `seconds` passed; returns pred's last value.
bool wait_until(const std::function<bool()>& pred, double seconds);

}  // namespace handcap::test
