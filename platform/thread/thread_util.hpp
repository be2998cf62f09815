// Per-thread helpers for long-lived engine threads: a name visible in `top -H`,
// gdb and perf, and optional pinning to one CPU. Called once at thread start
// (they make a system call; neither allocates).
#pragma once

#include <cstddef>
#include <string_view>

namespace handcap::platform {

enum class ThreadStatus { kOk, kInvalidArgument, kFailed };

// Linux limits thread names to 15 bytes: longer names are truncated.
ThreadStatus set_current_thread_name(std::string_view name) noexcept;

// Copies the calling thread's name into `out` (at least 16 bytes); returns
// kFailed when the system does not tell.
ThreadStatus current_thread_name(char* out, std::size_t size) noexcept;

// Restricts the calling thread to CPU `cpu` (0-based). kInvalidArgument when
// the CPU does not exist or is not in the process's allowed set.
ThreadStatus pin_current_thread_to_cpu(int cpu) noexcept;

// CPUs the process may run on (sched_getaffinity), at least 1.
int available_cpu_count() noexcept;

}  // namespace handcap::platform
