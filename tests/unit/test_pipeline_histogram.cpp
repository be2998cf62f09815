// LatencyHistogram: bin layout, percentile accuracy against exact order
// statistics, exact count/mean/min/max; platform thread helpers.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <span>
#include <thread>
#include <vector>

#include <sched.h>

#include <gtest/gtest.h>

#include "engine/pipeline/latency_histogram.hpp"
#include "platform/thread/thread_util.hpp"

using handcap::pipeline::LatencyHistogram;

TEST(PipelineHistogram, BinsAreContiguousWithBoundedRelativeWidth) {
  std::size_t previous_bin = 0;
  for (uint64_t v = 0; v < 200000; v += (v < 4096 ? 1 : 37)) {
    const std::size_t b = LatencyHistogram::bin_of(v);
    ASSERT_LE(LatencyHistogram::bin_lower(b), v);
    ASSERT_LT(v, LatencyHistogram::bin_lower(b) + LatencyHistogram::bin_width(b));
    ASSERT_GE(b, previous_bin);
    previous_bin = b;
  }
  for (std::size_t b = 1; b < 1000; ++b) {
    ASSERT_EQ(LatencyHistogram::bin_lower(b), LatencyHistogram::bin_lower(b - 1) + LatencyHistogram::bin_width(b - 1))
        << "bin " << b;
    if (b >= 64) {  // below 64 ns bins are exact
      ASSERT_LE(static_cast<double>(LatencyHistogram::bin_width(b)) / static_cast<double>(LatencyHistogram::bin_lower(b)),
                1.0 / 32 + 1e-12);
    }
  }
}

TEST(PipelineHistogram, PercentilesMatchExactOrderStatistics) {
  LatencyHistogram h;
  h.configure(10'000'000'000);
  // A skewed distribution of "latencies" from 20 us to ~80 ms.
  std::vector<int64_t> values;
  uint64_t state = 12345;
  for (int i = 0; i < 20000; ++i) {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    const double u = static_cast<double>(state >> 11) / 9007199254740992.0;
    values.push_back(static_cast<int64_t>(20'000.0 * std::exp(8.3 * u * u)));
  }
  for (int64_t v : values) h.record(v);
  std::vector<int64_t> sorted = values;
  std::sort(sorted.begin(), sorted.end());
  const auto exact = [&](double q) {
    const auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(sorted.size())));
    return static_cast<double>(sorted[std::max<std::size_t>(rank, 1) - 1]);
  };
  const auto summary = h.summary();
  EXPECT_EQ(summary.count, values.size());
  EXPECT_EQ(summary.min_ns, sorted.front());
  EXPECT_EQ(summary.max_ns, sorted.back());
  double sum = 0;
  for (int64_t v : values) sum += static_cast<double>(v);
  EXPECT_NEAR(summary.mean_ns, sum / static_cast<double>(values.size()), 1.0);
  for (double q : {0.01, 0.5, 0.9, 0.99, 0.999}) {
    const double want = exact(q);
    EXPECT_NEAR(static_cast<double>(h.percentile(q)), want, want / 64 + 1) << "q " << q;
  }
  EXPECT_NEAR(static_cast<double>(summary.p50_ns), exact(0.5), exact(0.5) / 64 + 1);
  EXPECT_NEAR(static_cast<double>(summary.p99_ns), exact(0.99), exact(0.99) / 64 + 1);
}

TEST(PipelineHistogram, EmptyResetAndOverflow) {
  LatencyHistogram h;
  h.configure(1'000'000);  // 1 ms range
  EXPECT_EQ(h.summary().count, 0u);
  EXPECT_EQ(h.percentile(0.5), 0);
  h.record(-5);               // clamps to 0
  h.record(5'000'000'000);    // beyond the range: last bin, max still exact
  const auto s = h.summary();
  EXPECT_EQ(s.count, 2u);
  EXPECT_EQ(s.min_ns, 0);
  EXPECT_EQ(s.max_ns, 5'000'000'000);
  EXPECT_EQ(h.percentile(1.0), 5'000'000'000);
  h.reset();
  EXPECT_EQ(h.summary().count, 0u);
  EXPECT_EQ(h.summary().max_ns, 0);
}

TEST(PipelinePlatformThread, NameIsSetAndTruncatedAndPinningChecksTheCpu) {
  using namespace handcap::platform;
  std::thread t([] {
    EXPECT_EQ(set_current_thread_name("hc-a-very-long-stage-name"), ThreadStatus::kOk);
    char name[16] = {};
    ASSERT_EQ(current_thread_name(name, sizeof(name)), ThreadStatus::kOk);
    EXPECT_STREQ(name, "hc-a-very-long-");
    EXPECT_EQ(set_current_thread_name(""), ThreadStatus::kInvalidArgument);
    cpu_set_t allowed;
    CPU_ZERO(&allowed);
    ASSERT_EQ(sched_getaffinity(0, sizeof(allowed), &allowed), 0);
    int cpu = 0;
    while (!CPU_ISSET(cpu, &allowed)) ++cpu;
    EXPECT_EQ(pin_current_thread_to_cpu(cpu), ThreadStatus::kOk);
    EXPECT_EQ(sched_getcpu(), cpu);
    EXPECT_EQ(pin_current_thread_to_cpu(-1), ThreadStatus::kInvalidArgument);
    EXPECT_EQ(pin_current_thread_to_cpu(100000), ThreadStatus::kInvalidArgument);
  });
  t.join();
  EXPECT_GE(available_cpu_count(), 1);
}

TEST(PipelinePlatformThread, PinningToASetRestrictsTheThreadToExactlyThoseCpus) {
  using namespace handcap::platform;
  const std::vector<int> cpus = allowed_cpus();
  ASSERT_FALSE(cpus.empty());
  EXPECT_EQ(static_cast<int>(cpus.size()), available_cpu_count());
  EXPECT_TRUE(std::is_sorted(cpus.begin(), cpus.end()));
  std::thread t([&] {
    // The last allowed CPU, then every allowed one: the mask is exactly the set.
    const std::vector<int> last = {cpus.back()};
    ASSERT_EQ(pin_current_thread_to_cpus(last), ThreadStatus::kOk);
    EXPECT_EQ(allowed_cpus(), last);
    EXPECT_EQ(sched_getcpu(), cpus.back());
    // Now CPUs outside the thread's allowed set are refused, and nothing changes.
    if (cpus.size() >= 2) {
      const std::vector<int> other = {cpus.front()};
      EXPECT_EQ(pin_current_thread_to_cpus(other), ThreadStatus::kInvalidArgument);
      EXPECT_EQ(allowed_cpus(), last);
    }
    EXPECT_EQ(pin_current_thread_to_cpus(std::span<const int>()), ThreadStatus::kInvalidArgument);
    const std::vector<int> bad = {cpus.back(), -1};
    EXPECT_EQ(pin_current_thread_to_cpus(bad), ThreadStatus::kInvalidArgument);
    EXPECT_EQ(allowed_cpus(), last);
  });
  t.join();
  EXPECT_EQ(allowed_cpus(), cpus) << "another thread's pinning leaves this one alone";
}
