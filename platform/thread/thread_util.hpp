// Per-thread helpers for long-lived engine threads: a name visible in `top -H`,
// gdb and perf, and optional pinning to CPUs. Called once at thread start
// (they make a system call; none of them allocates except allowed_cpus()).
#pragma once

#include <cstddef>
#include <span>
#include <string_view>
#include <vector>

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

// Restricts the calling thread to the CPUs in `cpus` (0-based, any order).
// kInvalidArgument when `cpus` is empty or names a CPU outside the calling
// thread's allowed set.
ThreadStatus pin_current_thread_to_cpus(std::span<const int> cpus) noexcept;

// CPUs the process may run on (sched_getaffinity), at least 1.
int available_cpu_count() noexcept;

// The calling thread's allowed CPUs in increasing order (empty if the system
// does not tell). Allocates: start-up only, before any thread is pinned.
std::vector<int> allowed_cpus();

}  // namespace handcap::platform
