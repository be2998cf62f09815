// Counting of allocations for the platform tests that check a per-frame path
// allocates nothing (defined in test_platform_v4l2.cpp).
//
// Two counters, whichever is in effect in the test binary:
//  - this file's own operator new replacement, declared weak so that another
//    replacement in the binary (tests/unit/test_pipeline_alloc.cpp replaces
//    operator new and malloc for the whole binary) wins without a link error;
//  - that other replacement's counter, when it exports
//      extern "C" uint64_t handcap_test_allocation_count();
//    (a weak reference here: null when nobody defines it).
#pragma once

#include <cstdint>

extern "C" uint64_t handcap_test_allocation_count() __attribute__((weak));

namespace handcap::test {

// True when one of the counters above sees this thread's operator new calls.
bool allocation_counting_works();
// Starts counting (this thread's calls; with the exported counter, all threads').
void begin_counting_allocations();
// Stops counting and returns the number of allocations since begin.
long long end_counting_allocations();
// Expects `allocations` (from end_counting_allocations) to be 0 when a counter
// is in effect, naming `what`; otherwise prints a NOTE that nothing was checked.
void expect_no_allocations(long long allocations, const char* what);

}  // namespace handcap::test
