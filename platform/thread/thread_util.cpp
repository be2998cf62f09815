#include "platform/thread/thread_util.hpp"

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <cstring>

namespace handcap::platform {

ThreadStatus set_current_thread_name(std::string_view name) noexcept {
  if (name.empty()) return ThreadStatus::kInvalidArgument;
  char buffer[16] = {};  // 15 bytes + NUL: the kernel's TASK_COMM_LEN
  const std::size_t n = std::min(name.size(), sizeof(buffer) - 1);
  std::memcpy(buffer, name.data(), n);
  return pthread_setname_np(pthread_self(), buffer) == 0 ? ThreadStatus::kOk : ThreadStatus::kFailed;
}

ThreadStatus current_thread_name(char* out, std::size_t size) noexcept {
  if (out == nullptr || size < 16) return ThreadStatus::kInvalidArgument;
  return pthread_getname_np(pthread_self(), out, size) == 0 ? ThreadStatus::kOk : ThreadStatus::kFailed;
}

ThreadStatus pin_current_thread_to_cpu(int cpu) noexcept {
  return pin_current_thread_to_cpus(std::span<const int>(&cpu, 1));
}

ThreadStatus pin_current_thread_to_cpus(std::span<const int> cpus) noexcept {
  if (cpus.empty()) return ThreadStatus::kInvalidArgument;
  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  if (sched_getaffinity(0, sizeof(allowed), &allowed) != 0) return ThreadStatus::kFailed;
  cpu_set_t wanted;
  CPU_ZERO(&wanted);
  for (const int cpu : cpus) {
    if (cpu < 0 || cpu >= CPU_SETSIZE || !CPU_ISSET(cpu, &allowed)) return ThreadStatus::kInvalidArgument;
    CPU_SET(cpu, &wanted);
  }
  return pthread_setaffinity_np(pthread_self(), sizeof(wanted), &wanted) == 0 ? ThreadStatus::kOk
                                                                               : ThreadStatus::kFailed;
}

int available_cpu_count() noexcept {
  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  if (sched_getaffinity(0, sizeof(allowed), &allowed) != 0) return 1;
  return std::max(1, CPU_COUNT(&allowed));
}

std::vector<int> allowed_cpus() {
  std::vector<int> out;
  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  if (sched_getaffinity(0, sizeof(allowed), &allowed) != 0) return out;
  for (int cpu = 0; cpu < CPU_SETSIZE; ++cpu)
    if (CPU_ISSET(cpu, &allowed)) out.push_back(cpu);
  return out;
}

}  // namespace handcap::platform
