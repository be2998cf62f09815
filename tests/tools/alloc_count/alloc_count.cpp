// LD_PRELOAD shim counting heap allocations of a whole process from outside
// (issue 7): malloc, calloc, realloc, aligned_alloc, posix_memalign, memalign
// and every operator new are interposed, counted, and passed to the next
// definition (dlsym RTLD_NEXT: glibc's allocator, libstdc++'s operator new).
// At exit the totals go to the file named by HANDCAP_ALLOC_COUNT_OUT, one
// "name count" per line, for the allocations made from main on; `total` is
// the number of C-level allocations (operator new reaches malloc, so it is
// inside `total` too; `new` says how many of them came through it), and
// `before_main` the number made while the libraries were loaded.
//
//   HANDCAP_ALLOC_COUNT_OUT=counts.txt LD_PRELOAD=libhandcap_alloc_count.so handcap bench ...
//
// Nothing here allocates: the counters are atomics, the report is written with
// open/write, and the few allocations dlsym makes while the real functions are
// being looked up come from a static bootstrap arena that free() recognises.
#include <dlfcn.h>
#include <execinfo.h>
#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <new>

namespace {

using MallocFn = void* (*)(size_t);
using CallocFn = void* (*)(size_t, size_t);
using ReallocFn = void* (*)(void*, size_t);
using FreeFn = void (*)(void*);
using AlignedAllocFn = void* (*)(size_t, size_t);
using PosixMemalignFn = int (*)(void**, size_t, size_t);
using MemalignFn = void* (*)(size_t, size_t);
using NewFn = void* (*)(size_t);
using NewAlignedFn = void* (*)(size_t, std::align_val_t);
using NewNothrowFn = void* (*)(size_t, const std::nothrow_t&);
using NewAlignedNothrowFn = void* (*)(size_t, std::align_val_t, const std::nothrow_t&);

struct Real {
  MallocFn malloc = nullptr;
  CallocFn calloc = nullptr;
  ReallocFn realloc = nullptr;
  FreeFn free = nullptr;
  AlignedAllocFn aligned_alloc = nullptr;
  PosixMemalignFn posix_memalign = nullptr;
  MemalignFn memalign = nullptr;
  NewFn op_new = nullptr, op_new_array = nullptr;
  NewAlignedFn op_new_aligned = nullptr, op_new_array_aligned = nullptr;
  NewNothrowFn op_new_nothrow = nullptr, op_new_array_nothrow = nullptr;
  NewAlignedNothrowFn op_new_aligned_nothrow = nullptr, op_new_array_aligned_nothrow = nullptr;
};
Real real;

enum Counter { kMalloc, kCalloc, kRealloc, kAlignedAlloc, kPosixMemalign, kMemalign, kNew, kCounters };
constexpr const char* kNames[kCounters] = {"malloc", "calloc", "realloc", "aligned_alloc",
                                           "posix_memalign", "memalign", "new"};
// Phase 0: loading, before main (shared-library and static constructors).
// Phase 1: from main on, exit included. Only phase 1 is the program's own
// doing: some libraries calibrate themselves at load time and allocate a
// number of times that depends on the machine's load (libhwy measuring its
// timer: about 500 allocations, a few hundred more on a loaded machine),
// which would drown a per-frame count.
std::atomic<int> phase{0};
std::atomic<uint64_t> counts[2][kCounters];
std::atomic<uint64_t> bytes[2];

void count(Counter c, size_t size) {
  const int ph = phase.load(std::memory_order_relaxed);
  counts[ph][c].fetch_add(1, std::memory_order_relaxed);
  bytes[ph].fetch_add(size, std::memory_order_relaxed);
}

// Call sites (HANDCAP_ALLOC_COUNT_SITES=path) of the operator new calls made
// from main on: the first kSiteFrames return addresses above operator new,
// hashed into a fixed open-addressing table, and written at exit as
// "count object+offset ..." lines for addr2line (a full table drops sites:
// `sites_lost` in the counts). A thread already inside backtrace() is not
// traced again.
constexpr int kSiteFrames = 6;
constexpr int kSiteSlots = 8192;
struct Site {
  std::atomic<uint64_t> key{0};
  std::atomic<uint64_t> count{0};
  void* frames[kSiteFrames] = {};
};
Site sites[kSiteSlots];
std::atomic<uint64_t> sites_lost{0};
std::atomic<bool> trace_sites{false};
__thread int in_trace __attribute__((tls_model("initial-exec"))) = 0;

__attribute__((noinline)) void record_site() {
  if (!trace_sites.load(std::memory_order_relaxed) || in_trace || phase.load(std::memory_order_relaxed) == 0) return;
  in_trace = 1;
  void* raw[kSiteFrames + 2];
  const int n = ::backtrace(raw, kSiteFrames + 2);
  in_trace = 0;
  // raw[0] is record_site, raw[1] the operator new of this shim.
  void* frames[kSiteFrames] = {};
  uint64_t key = 1469598103934665603ull;
  for (int i = 2; i < n; ++i) {
    frames[i - 2] = raw[i];
    key = (key ^ reinterpret_cast<uintptr_t>(raw[i])) * 1099511628211ull;
  }
  if (key == 0) key = 1;
  for (int probe = 0; probe < kSiteSlots; ++probe) {
    Site& s = sites[(key + static_cast<uint64_t>(probe)) % kSiteSlots];
    uint64_t current = s.key.load(std::memory_order_acquire);
    if (current == 0 && s.key.compare_exchange_strong(current, key)) {
      std::memcpy(s.frames, frames, sizeof frames);  // read only at exit
      current = key;
    }
    if (current == key) {
      s.count.fetch_add(1, std::memory_order_relaxed);
      return;
    }
  }
  sites_lost.fetch_add(1, std::memory_order_relaxed);
}

__attribute__((always_inline)) inline void count_new() {
  counts[phase.load(std::memory_order_relaxed)][kNew].fetch_add(1, std::memory_order_relaxed);
  record_site();
}

// Bootstrap arena for allocations made while dlsym resolves the real functions.
alignas(64) char arena[64 * 1024];
std::atomic<size_t> arena_used{0};
bool in_arena(const void* p) { return p >= arena && p < arena + sizeof arena; }
void* arena_alloc(size_t size) {
  const size_t rounded = (size + 63) & ~size_t{63};
  const size_t at = arena_used.fetch_add(rounded);
  return at + rounded <= sizeof arena ? arena + at : nullptr;
}

// Not thread_local: a TLS access from a preloaded library may itself allocate.
// Resolution runs once, at the process's first allocation.
std::atomic<bool> resolving{false};

template <typename Fn>
Fn next(const char* name) {
  return reinterpret_cast<Fn>(::dlsym(RTLD_NEXT, name));
}

void resolve() {
  if (real.malloc || resolving.exchange(true)) return;
  real.calloc = next<CallocFn>("calloc");
  real.realloc = next<ReallocFn>("realloc");
  real.free = next<FreeFn>("free");
  real.aligned_alloc = next<AlignedAllocFn>("aligned_alloc");
  real.posix_memalign = next<PosixMemalignFn>("posix_memalign");
  real.memalign = next<MemalignFn>("memalign");
  real.op_new = next<NewFn>("_Znwm");
  real.op_new_array = next<NewFn>("_Znam");
  real.op_new_aligned = next<NewAlignedFn>("_ZnwmSt11align_val_t");
  real.op_new_array_aligned = next<NewAlignedFn>("_ZnamSt11align_val_t");
  real.op_new_nothrow = next<NewNothrowFn>("_ZnwmRKSt9nothrow_t");
  real.op_new_array_nothrow = next<NewNothrowFn>("_ZnamRKSt9nothrow_t");
  real.op_new_aligned_nothrow = next<NewAlignedNothrowFn>("_ZnwmSt11align_val_tRKSt9nothrow_t");
  real.op_new_array_aligned_nothrow = next<NewAlignedNothrowFn>("_ZnamSt11align_val_tRKSt9nothrow_t");
  real.malloc = next<MallocFn>("malloc");  // last: it marks the table complete
  resolving = false;
}

void put_number(char*& p, uint64_t v) {
  char digits[24];
  int n = 0;
  do {
    digits[n++] = static_cast<char>('0' + v % 10);
    v /= 10;
  } while (v > 0);
  while (n > 0) *p++ = digits[--n];
}

void put_line(char*& p, const char* name, uint64_t v) {
  for (const char* c = name; *c; ++c) *p++ = *c;
  *p++ = ' ';
  put_number(p, v);
  *p++ = '\n';
}

void put_hex(char*& p, uint64_t v) {
  *p++ = '0';
  *p++ = 'x';
  char digits[20];
  int n = 0;
  do {
    digits[n++] = "0123456789abcdef"[v & 15];
    v >>= 4;
  } while (v > 0);
  while (n > 0) *p++ = digits[--n];
}

void report_sites(const char* path) {
  const int fd = ::open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return;
  char line[kSiteFrames * 300 + 64];
  for (const Site& s : sites) {
    if (s.key.load() == 0) continue;
    char* p = line;
    put_number(p, s.count.load());
    for (void* f : s.frames) {
      if (!f) break;
      Dl_info info{};
      // The return address minus one lies inside the calling instruction.
      const uintptr_t at = reinterpret_cast<uintptr_t>(f) - 1;
      *p++ = ' ';
      if (::dladdr(reinterpret_cast<void*>(at), &info) && info.dli_fname) {
        for (const char* c = info.dli_fname; *c && p < line + sizeof line - 64; ++c) *p++ = *c;
        *p++ = '+';
        put_hex(p, at - reinterpret_cast<uintptr_t>(info.dli_fbase));
      } else {
        put_hex(p, at);
      }
    }
    *p++ = '\n';
    const ssize_t ignored = ::write(fd, line, static_cast<size_t>(p - line));
    (void)ignored;
  }
  ::close(fd);
}

__attribute__((destructor)) void report() {
  const char* site_path = std::getenv("HANDCAP_ALLOC_COUNT_SITES");
  if (trace_sites.load() && site_path && *site_path) report_sites(site_path);
  const char* path = std::getenv("HANDCAP_ALLOC_COUNT_OUT");
  if (!path || !*path) return;
  char text[1024];
  char* p = text;
  uint64_t total = 0, before_main = 0;
  for (int c = 0; c < kCounters; ++c) {
    const uint64_t v = counts[1][c].load();
    put_line(p, kNames[c], v);
    if (c != kNew) {
      total += v;
      before_main += counts[0][c].load();
    }
  }
  put_line(p, "total", total);
  put_line(p, "bytes", bytes[1].load());
  put_line(p, "before_main", before_main);
  put_line(p, "main_seen", phase.load() == 1 ? 1 : 0);
  put_line(p, "sites_lost", sites_lost.load());
  const int fd = ::open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return;
  const ssize_t ignored = ::write(fd, text, static_cast<size_t>(p - text));
  (void)ignored;
  ::close(fd);
}

using MainFn = int (*)(int, char**, char**);
MainFn real_main = nullptr;

int counted_main(int argc, char** argv, char** envp) {
  // Sites are traced from here on, once libc is fully up (the first
  // backtrace() loads libgcc_s: before main, not counted).
  const char* site_path = std::getenv("HANDCAP_ALLOC_COUNT_SITES");
  if (site_path && *site_path) {
    void* warm[2];
    ::backtrace(warm, 2);
    trace_sites = true;
  }
  phase.store(1);
  return real_main(argc, argv, envp);
}

}  // namespace

extern "C" {

void* malloc(size_t size) {
  resolve();
  if (!real.malloc) return arena_alloc(size);
  count(kMalloc, size);
  return real.malloc(size);
}

void* calloc(size_t n, size_t size) {
  resolve();
  if (!real.calloc) return arena_alloc(n * size);  // the arena is zeroed static storage
  count(kCalloc, n * size);
  return real.calloc(n, size);
}

void* realloc(void* p, size_t size) {
  resolve();
  if (in_arena(p) || !real.realloc) {
    void* q = real.malloc ? real.malloc(size) : arena_alloc(size);
    if (q && p) {
      const size_t room = static_cast<size_t>(arena + sizeof arena - static_cast<char*>(p));
      std::memcpy(q, p, size < room ? size : room);  // arena blocks are never freed nor resized
    }
    return q;
  }
  count(kRealloc, size);
  return real.realloc(p, size);
}

void free(void* p) {
  if (!p || in_arena(p)) return;
  resolve();
  if (real.free) real.free(p);
}

void* aligned_alloc(size_t alignment, size_t size) {
  resolve();
  count(kAlignedAlloc, size);
  return real.aligned_alloc(alignment, size);
}

int posix_memalign(void** out, size_t alignment, size_t size) {
  resolve();
  count(kPosixMemalign, size);
  return real.posix_memalign(out, alignment, size);
}

void* memalign(size_t alignment, size_t size) {
  resolve();
  count(kMemalign, size);
  return real.memalign(alignment, size);
}

// The program's main is wrapped so that counting phase 1 starts with it:
// glibc's start-up calls main through here (the executable's reference to
// __libc_start_main binds to this preloaded definition first).
using StartMainFn = int (*)(MainFn, int, char**, void (*)(), void (*)(), void (*)(), void*);
int __libc_start_main(MainFn main, int argc, char** argv, void (*init)(), void (*fini)(), void (*rtld_fini)(),
                      void* stack_end) {
  const auto next_start = next<StartMainFn>("__libc_start_main");
  real_main = main;
  return next_start(counted_main, argc, argv, init, fini, rtld_fini, stack_end);
}

}  // extern "C"

// operator new: counted, then libstdc++'s (which calls malloc above).
void* operator new(size_t size) {
  resolve();
  count_new();
  return real.op_new(size);
}
void* operator new[](size_t size) {
  resolve();
  count_new();
  return real.op_new_array(size);
}
void* operator new(size_t size, std::align_val_t a) {
  resolve();
  count_new();
  return real.op_new_aligned(size, a);
}
void* operator new[](size_t size, std::align_val_t a) {
  resolve();
  count_new();
  return real.op_new_array_aligned(size, a);
}
void* operator new(size_t size, const std::nothrow_t& t) noexcept {
  resolve();
  count_new();
  return real.op_new_nothrow(size, t);
}
void* operator new[](size_t size, const std::nothrow_t& t) noexcept {
  resolve();
  count_new();
  return real.op_new_array_nothrow(size, t);
}
void* operator new(size_t size, std::align_val_t a, const std::nothrow_t& t) noexcept {
  resolve();
  count_new();
  return real.op_new_aligned_nothrow(size, a, t);
}
void* operator new[](size_t size, std::align_val_t a, const std::nothrow_t& t) noexcept {
  resolve();
  count_new();
  return real.op_new_array_aligned_nothrow(size, a, t);
}
