// libFuzzer target: the pose CSV (docs/formats.md section 3: init.csv,
// truth.csv, --pose-from, the tracker's output) through parse_pose_csv, the
// reader read_pose_csv wraps. Any input must either parse into records that
// keep the format's rules (frames increasing, finite values, s > 0, a
// rotation), or be refused with a one-line FormatError naming the file and
// line (fuzz_common.hpp). Every parsed row then goes through the start-up
// bounds (check_pose_in_view, which must accept it or refuse it the same way)
// and, whatever they say, is drawn into a small depth raster and label
// raster: no value may write outside them (ASan) or convert out of range
// (UBSan). The corpus holds the huge and tiny scales and translations.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "engine/io/pose_csv.hpp"
#include "engine/model/hand_raster.hpp"
#include "engine/model/kinematics.hpp"
#include "kernels/raster/depth_raster.hpp"
#include "kernels/raster/label_raster.hpp"
#include "tests/fuzz/fuzz_common.hpp"

namespace {

// The image the rows are checked against and drawn into.
constexpr int kWidth = 64, kHeight = 48;

// Draws the model at `r` into both rasters; their touched boxes must stay inside.
void draw_row(const handcap::PoseRecord& r, std::string_view text) {
  using namespace handcap;
  static const HandModel& model = default_hand_model();
  static HandRasterizer rasterizer = [] {
    HandRasterizer h;
    h.configure(model);
    return h;
  }();
  static kernels::DepthRaster depth = [] {
    kernels::DepthRaster d;
    d.configure(kWidth, kHeight, true);
    return d;
  }();
  static kernels::LabelRaster labels = [] {
    kernels::LabelRaster l;
    l.configure(kWidth, kHeight);
    return l;
  }();
  depth.clear();
  rasterizer.draw(model, forward_kinematics(model, r.joints), r.pose, RasterWindow{}, depth);
  const kernels::PixelBox& b = depth.touched();
  if (!b.empty() && (b.x0 < 0 || b.y0 < 0 || b.x1 >= kWidth || b.y1 >= kHeight))
    fuzz::finding("the depth raster touched pixels outside itself", text);
  // The palm polygon straight into the label raster (fast and reference paths).
  float xs[64], ys[64];
  int n = 0;
  for (const Eigen::Vector2d& v : model.palm_polygon) {
    if (n == 64) break;
    const Eigen::Vector2d p = project(r.pose, Eigen::Vector3d(v.x(), v.y(), 0.0));
    xs[n] = static_cast<float>(p.x());
    ys[n] = static_cast<float>(p.y());
    ++n;
  }
  labels.clear();
  labels.fill(xs, ys, n, 1);
  labels.fill_reference(xs, ys, n, 2);
  const kernels::PixelBox& lb = labels.touched();
  if (!lb.empty() && (lb.x0 < 0 || lb.y0 < 0 || lb.x1 >= kWidth || lb.y1 >= kHeight))
    fuzz::finding("the label raster touched pixels outside itself", text);
}

}  // namespace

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
    try {
      check_pose_in_view(r, default_hand_model(), kWidth, kHeight, "init.csv");
    } catch (const FormatError& e) {
      fuzz::check_rejection(e, "init.csv");
    }
    draw_row(r, text);
  }
  return 0;
}
