// Progress of long work on a terminal: a single status line on stderr,
// redrawn at most 10 times a second, and nothing at all when stderr is not a
// terminal (so logs and pipes stay clean).
#pragma once

#include <chrono>
#include <string>

namespace handcap::platform {

class Progress {
 public:
  Progress(std::string label, long long total);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void update(long long done) noexcept;
  void finish() noexcept;

 private:
  std::string label_;
  long long total_;
  bool enabled_;
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_, last_;
};

}  // namespace handcap::platform
