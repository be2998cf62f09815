// libFuzzer target: the pose CSV (docs/formats.md section 3) through
// parse_pose_csv, the reader read_pose_csv wraps. Any input must either parse
// into records that keep the format's rules (frames increasing, finite values,
// s > 0, a rotation), or be refused with a one-line FormatError naming the file
// and line (fuzz_common.hpp).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "engine/io/pose_csv.hpp"
#include "tests/fuzz/fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace handcap;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  std::vector<PoseRecord> records;
  try {
    records = parse_pose_csv(text, "truth.csv");
  } catch (const FormatError& e) {
    fuzz::check_rejection(e, "truth.csv");
    return 0;
  }
  int previous = -1;
  for (const PoseRecord& r : records) {
    if (r.frame <= previous) fuzz::finding("frames not strictly increasing", text);
    previous = r.frame;
    if (!(r.pose.s > 0.0) || !std::isfinite(r.pose.s) || !std::isfinite(r.pose.tx) || !std::isfinite(r.pose.ty))
      fuzz::finding("scale or translation not finite and positive", text);
    if (!r.pose.R.allFinite() || std::abs(r.pose.R.determinant() - 1.0) > 1e-6 ||
        !(r.pose.R * r.pose.R.transpose()).isIdentity(1e-6))
      fuzz::finding("R is not a rotation", text);
    for (const double a : r.joints)
      if (!std::isfinite(a) || std::abs(a) > 360.0) fuzz::finding("joint angle not finite or beyond 360", text);
  }
  return 0;
}
