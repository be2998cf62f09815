#include "platform/terminal/progress.hpp"

#include <cstdio>

#include <unistd.h>

namespace handcap::platform {

Progress::Progress(std::string label, long long total)
    : label_(std::move(label)), total_(total), enabled_(::isatty(STDERR_FILENO) == 1) {
  start_ = last_ = std::chrono::steady_clock::now();
}

Progress::~Progress() { finish(); }

void Progress::update(long long done) noexcept {
  if (!enabled_ || finished_) return;
  const auto now = std::chrono::steady_clock::now();
  if (done < total_ && now - last_ < std::chrono::milliseconds(100)) return;
  last_ = now;
  const double secs = std::chrono::duration<double>(now - start_).count();
  const int pct = total_ > 0 ? static_cast<int>(100.0 * static_cast<double>(done) / static_cast<double>(total_)) : 100;
  std::fprintf(stderr, "\r%s: %lld/%lld (%d%%) %.1fs", label_.c_str(), done, total_, pct, secs);
  std::fflush(stderr);
}

void Progress::finish() noexcept {
  if (!enabled_ || finished_) return;
  finished_ = true;
  std::fputc('\n', stderr);
}

}  // namespace handcap::platform
