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
  if (cpu < 0 || cpu >= CPU_SETSIZE) return ThreadStatus::kInvalidArgument;
  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  if (sched_getaffinity(0, sizeof(allowed), &allowed) != 0) return ThreadStatus::kFailed;
  if (!CPU_ISSET(cpu, &allowed)) return ThreadStatus::kInvalidArgument;
  cpu_set_t one;
  CPU_ZERO(&one);
  CPU_SET(cpu, &one);
  return pthread_setaffinity_np(pthread_self(), sizeof(one), &one) == 0 ? ThreadStatus::kOk
                                                                         : ThreadStatus::kFailed;
}

int available_cpu_count() noexcept {
  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  if (sched_getaffinity(0, sizeof(allowed), &allowed) != 0) return 1;
  return std::max(1, CPU_COUNT(&allowed));
}

}  // namespace handcap::platform
