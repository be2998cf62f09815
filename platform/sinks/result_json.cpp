#include "platform/sinks/result_json.hpp"

#include "engine/model/pose.hpp"
#include "engine/model/hand_model.hpp"

namespace handcap {

std::string_view format_result_json(platform::JsonLine& j, const FrameResult& r, double latency_ms) noexcept {
  // Significant digits at least as fine as the CSV's fixed decimals for any
  // sensible magnitude (px < 1e5, degrees < 1e3).
  j.clear();
  j.begin_object();
  j.key("frame");
  j.value(static_cast<long long>(r.frame));
  j.key("status");
  j.value(status_text(r.status));
  const Eigen::Quaterniond q = quaternion_from_rotation(r.pose.R);
  j.key("pose");
  j.begin_object();
  j.key("tx");
  j.value(r.pose.tx, 9);
  j.key("ty");
  j.value(r.pose.ty, 9);
  j.key("s");
  j.value(r.pose.s, 9);
  j.key("qw");
  j.value(q.w(), 9);
  j.key("qx");
  j.value(q.x(), 9);
  j.key("qy");
  j.value(q.y(), 9);
  j.key("qz");
  j.value(q.z(), 9);
  j.end_object();
  j.key("joints");
  j.begin_object();
  for (int k = 0; k < kJoints; ++k) {
    j.key(kJointColumns[static_cast<size_t>(k)]);
    j.value(r.joints[static_cast<size_t>(k)], 7);
  }
  j.end_object();
  j.key("keypoints");
  j.begin_array();
  for (const Eigen::Vector2d& k : r.keypoints) {
    j.begin_array();
    j.value(k.x(), 8);
    j.value(k.y(), 8);
    j.end_array();
  }
  j.end_array();
  j.key("score");
  j.value(r.score, 6);
  j.key("latency_ms");
  j.value(latency_ms, 6);
  j.end_object();
  return j.finish();
}

}  // namespace handcap
