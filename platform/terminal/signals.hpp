// SIGINT, SIGTERM and SIGHUP as a flag the engine polls between frames (and
// inside its long loops): the run stops within a bounded time, flushes what it
// has, and exits with exit_code::kInterrupted (platform/errors.hpp). A second
// of these signals exits at once (status 130) after removing the temporary
// files registered below, so a stuck run can always be ended and still leaves
// every old output whole (platform/files/output_file.hpp).
#pragma once

namespace handcap::platform {

// Installs the handlers (idempotent). The handler stores an atomic flag; on
// the second signal it unlinks the registered paths and calls _exit(130).
void install_stop_signals() noexcept;
bool stop_signalled() noexcept;
// For tests: clears the flag.
void clear_stop_signal() noexcept;

// Paths the second-signal exit removes (at most kMaxCleanupPaths, each shorter
// than kMaxCleanupPathBytes; longer ones are not registered and false is
// returned). Not for the hot path: takes a lock the handler does not.
inline constexpr int kMaxCleanupPaths = 16;
inline constexpr int kMaxCleanupPathBytes = 4096;
bool register_cleanup_path(const char* path) noexcept;
void unregister_cleanup_path(const char* path) noexcept;

}  // namespace handcap::platform
