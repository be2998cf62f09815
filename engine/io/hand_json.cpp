#include "engine/io/hand_json.hpp"

#include <cmath>
#include <cstdio>

#include "engine/io/json_fields.hpp"
#include "platform/files/output_file.hpp"

namespace handcap {

namespace {

constexpr double kMaxCoordMm = 1000.0;  // a hand model larger than a metre is not a hand
constexpr double kMaxAngleDeg = 360.0;

Eigen::Vector2d point2(const json_fields::Reader& rd, const nlohmann::json& v, const std::string& path) {
  const auto& a = rd.array(v, path, 2, 2);
  return {rd.number(a[0], json_fields::Reader::index(path, 0), -kMaxCoordMm, kMaxCoordMm),
          rd.number(a[1], json_fields::Reader::index(path, 1), -kMaxCoordMm, kMaxCoordMm)};
}

std::array<double, 3> positive3(const json_fields::Reader& rd, const nlohmann::json& v, const std::string& path) {
  const auto& a = rd.array(v, path, 3, 3);
  std::array<double, 3> out{};
  for (size_t i = 0; i < 3; ++i) {
    const std::string p = json_fields::Reader::index(path, i);
    out[i] = rd.number(a[i], p, -kMaxCoordMm, kMaxCoordMm);
    if (!(out[i] > 0.0)) rd.fail(p, "must be > 0");
  }
  return out;
}

}  // namespace

HandModel parse_hand_json(std::string_view text, std::string_view source) {
  using json_fields::Reader;
  const Reader rd(source);
  const nlohmann::json root = rd.parse(text);
  if (!root.is_object()) rd.fail("", "top level must be a JSON object");

  const std::string format = rd.string(rd.member(root, "", "format"), "format");
  if (format != "cardboard-hand/1") rd.fail("format", "expected \"cardboard-hand/1\", got " + quote_input(format));

  HandModel model;
  if (const auto* name = rd.optional_member(root, "", "name")) model.name = rd.string(*name, "name");

  const auto& palm = rd.member(root, "", "palm");
  const auto& poly = rd.array(rd.member(palm, "palm", "polygon"), "palm.polygon", 3, kMaxPalmVertices);
  for (size_t i = 0; i < poly.size(); ++i) model.palm_polygon.push_back(point2(rd, poly[i], Reader::index("palm.polygon", i)));
  if (!polygon_is_simple(model.palm_polygon)) rd.fail("palm.polygon", "must be a simple polygon (edges cross or vertices repeat)");
  if (!(polygon_signed_area(model.palm_polygon) > 0.0)) rd.fail("palm.polygon", "must be counter-clockwise with non-zero area");
  model.wrist = point2(rd, rd.member(palm, "palm", "wrist"), "palm.wrist");

  const auto& fingers = rd.member(root, "", "fingers");
  if (!fingers.is_object()) rd.fail("fingers", "must be an object");
  for (int f = 0; f < kFingers; ++f) {
    const std::string fname(kFingerNames[f]);
    const std::string path = "fingers." + fname;
    const auto& fj = rd.member(fingers, "fingers", fname.c_str());
    if (!fj.is_object()) rd.fail(path, "must be an object");
    FingerModel& fm = model.fingers[f];
    fm.base = point2(rd, rd.member(fj, path, "base"), path + ".base");
    fm.rest_angle_deg = rd.number(rd.member(fj, path, "rest_angle"), path + ".rest_angle", -kMaxAngleDeg, kMaxAngleDeg);
    fm.twist_deg = rd.number(rd.member(fj, path, "twist"), path + ".twist", -kMaxAngleDeg, kMaxAngleDeg);
    fm.lengths = positive3(rd, rd.member(fj, path, "lengths"), path + ".lengths");
    fm.widths = positive3(rd, rd.member(fj, path, "widths"), path + ".widths");
    fm.limits = default_limits(f);
    if (const auto* lim = rd.optional_member(fj, path, "limits")) {
      const std::string lpath = path + ".limits";
      if (!lim->is_object()) rd.fail(lpath, "must be an object");
      for (int j = 0; j < kJointsPerFinger; ++j) {
        const std::string key(kLimitKeys[j]);
        const auto it = lim->find(key);
        if (it == lim->end()) continue;  // per-key default
        const std::string kpath = lpath + "." + key;
        const auto& pair = rd.array(*it, kpath, 2, 2);
        const double lo = rd.number(pair[0], Reader::index(kpath, 0), -180.0, 180.0);
        const double hi = rd.number(pair[1], Reader::index(kpath, 1), -180.0, 180.0);
        if (lo > hi) rd.fail(kpath, "lower limit is above the upper limit");
        fm.limits[j] = {lo, hi};
      }
    }
  }
  return model;
}

HandModel read_hand_json(const std::string& path) { return parse_hand_json(read_text_file(path, kMaxJsonBytes), path); }

std::string hand_json_string(const HandModel& model) {
  nlohmann::ordered_json root;
  root["format"] = "cardboard-hand/1";
  root["name"] = model.name;
  nlohmann::ordered_json poly = nlohmann::ordered_json::array();
  for (const auto& p : model.palm_polygon) poly.push_back({p.x(), p.y()});
  root["palm"]["polygon"] = poly;
  root["palm"]["wrist"] = {model.wrist.x(), model.wrist.y()};
  for (int f = 0; f < kFingers; ++f) {
    const FingerModel& fm = model.fingers[f];
    nlohmann::ordered_json fj;
    fj["base"] = {fm.base.x(), fm.base.y()};
    fj["rest_angle"] = fm.rest_angle_deg;
    fj["twist"] = fm.twist_deg;
    fj["lengths"] = {fm.lengths[0], fm.lengths[1], fm.lengths[2]};
    fj["widths"] = {fm.widths[0], fm.widths[1], fm.widths[2]};
    for (int j = 0; j < kJointsPerFinger; ++j)
      fj["limits"][std::string(kLimitKeys[j])] = {fm.limits[j].lo, fm.limits[j].hi};
    root["fingers"][std::string(kFingerNames[f])] = fj;
  }
  return root.dump(2) + "\n";
}

void write_hand_json(const std::string& path, const HandModel& model) {
  const std::string text = hand_json_string(model);
  platform::write_output_file(path, [&](std::FILE* f) { return std::fwrite(text.data(), 1, text.size(), f) == text.size(); });
}

}  // namespace handcap
