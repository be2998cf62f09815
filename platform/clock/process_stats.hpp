// Process resource readings for benchmarks and soak tests (Linux /proc).
#pragma once

namespace handcap::platform {

// Resident set size in MiB (/proc/self/statm), 0 when unavailable.
double resident_mib() noexcept;
// Peak resident set size in MiB (getrusage), 0 when unavailable.
double peak_resident_mib() noexcept;
// CPU time (user + system) of the whole process so far, in seconds (getrusage).
double process_cpu_seconds() noexcept;

}  // namespace handcap::platform
