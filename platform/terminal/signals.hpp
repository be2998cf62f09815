// SIGINT / SIGTERM as a flag the engine polls between frames: the run stops
// within a bounded time, flushes what it has, and exits with
// exit_code::kInterrupted (platform/errors.hpp).
#pragma once

namespace handcap::platform {

// Installs the handlers (idempotent). The handler only stores an atomic flag.
void install_stop_signals() noexcept;
bool stop_signalled() noexcept;
// For tests: clears the flag.
void clear_stop_signal() noexcept;

}  // namespace handcap::platform
