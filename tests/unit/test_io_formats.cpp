// Readers and writers of hand.json, sequence.json and the pose CSV
// (formats.md): round trips, and rejection of every kind of malformed field
// with a message naming the file, the field or line, and the reason.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "engine/data/embedded.hpp"
#include "engine/io/format_error.hpp"
#include "engine/io/hand_json.hpp"
#include "engine/io/pose_csv.hpp"
#include "engine/io/sequence_json.hpp"
#include "platform/sources/frame_pattern.hpp"
#include "tests/support/test_support.hpp"

using namespace handcap;

namespace {

std::string spec_example() { return std::string(embedded::hand_default_json()); }

// Expects parse_hand_json to throw a FormatError whose message contains `needle`.
void expect_hand_rejected(const nlohmann::json& j, const std::string& needle) {
  try {
    parse_hand_json(j.dump(), "hand.json");
    ADD_FAILURE() << "accepted: " << needle;
  } catch (const FormatError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("hand.json"), std::string::npos) << what;
    EXPECT_NE(what.find(needle), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << "one line: " << what;
  }
}

}  // namespace

TEST(HandJson, SpecExampleParses) {
  const HandModel m = parse_hand_json(spec_example(), "example");
  EXPECT_EQ(m.name, "adult-right");
  ASSERT_EQ(m.palm_polygon.size(), 8u);
  EXPECT_EQ(m.fingers[kThumb].twist_deg, -45);
  EXPECT_EQ(m.fingers[kMiddle].lengths[0], 45);
  // Limits given explicitly for thumb and index; defaults elsewhere.
  EXPECT_EQ(m.fingers[kThumb].limits[kFlex3].lo, -10);
  EXPECT_EQ(m.fingers[kRing].limits[kFlex2].hi, 110);
  EXPECT_EQ(m.fingers[kRing].limits[kAbd].lo, -25);
}

TEST(HandJson, RoundTrip) {
  const HandModel a = parse_hand_json(spec_example(), "example");
  const HandModel b = parse_hand_json(hand_json_string(a), "again");
  EXPECT_EQ(hand_json_string(a), hand_json_string(b));
}

TEST(HandJson, UnknownFieldsIgnoredPartialLimitsDefaulted) {
  nlohmann::json j = nlohmann::json::parse(spec_example());
  j["future_field"] = {1, 2, 3};
  j["fingers"]["ring"]["colour"] = "blue";
  j["fingers"]["ring"]["limits"] = {{"abd", {-5, 5}}};
  const HandModel m = parse_hand_json(j.dump(), "x");
  EXPECT_EQ(m.fingers[kRing].limits[kAbd].hi, 5);
  EXPECT_EQ(m.fingers[kRing].limits[kFlex1].hi, 90);
}

TEST(HandJson, RejectsMalformed) {
  const nlohmann::json base = nlohmann::json::parse(spec_example());
  auto with = [&](auto edit) {
    nlohmann::json j = base;
    edit(j);
    return j;
  };
  expect_hand_rejected(with([](auto& j) { j["format"] = "cardboard-hand/2"; }), "format");
  expect_hand_rejected(with([](auto& j) { j.erase("format"); }), "format: missing");
  expect_hand_rejected(with([](auto& j) { j.erase("palm"); }), "palm: missing");
  expect_hand_rejected(with([](auto& j) { j["palm"]["polygon"] = {{0, 0}, {1, 0}}; }), "palm.polygon");
  expect_hand_rejected(with([](auto& j) { j["palm"]["polygon"][2] = {1, "x"}; }), "palm.polygon[2][1]");
  expect_hand_rejected(with([](auto& j) { j["palm"]["polygon"][0] = {1, 2, 3}; }), "palm.polygon[0]");
  expect_hand_rejected(with([](auto& j) {
                         j["palm"]["polygon"] = {{0, 0}, {0, 10}, {10, 10}, {10, 0}};  // clockwise
                       }),
                       "counter-clockwise");
  expect_hand_rejected(with([](auto& j) { j["palm"]["polygon"] = {{0, 0}, {10, 10}, {10, 0}, {0, 10}}; }), "simple");
  expect_hand_rejected(with([](auto& j) { j["palm"].erase("wrist"); }), "palm.wrist");
  expect_hand_rejected(with([](auto& j) { j["fingers"].erase("little"); }), "fingers.little");
  expect_hand_rejected(with([](auto& j) { j["fingers"]["index"]["lengths"] = {40, 24}; }), "fingers.index.lengths");
  expect_hand_rejected(with([](auto& j) { j["fingers"]["index"]["lengths"][1] = 0; }), "fingers.index.lengths[1]");
  expect_hand_rejected(with([](auto& j) { j["fingers"]["ring"]["widths"][2] = -3; }), "fingers.ring.widths[2]");
  expect_hand_rejected(with([](auto& j) { j["fingers"]["ring"]["rest_angle"] = "five"; }), "fingers.ring.rest_angle");
  expect_hand_rejected(with([](auto& j) { j["fingers"]["thumb"].erase("twist"); }), "fingers.thumb.twist");
  expect_hand_rejected(with([](auto& j) { j["fingers"]["thumb"]["base"] = {30}; }), "fingers.thumb.base");
  expect_hand_rejected(with([](auto& j) { j["fingers"]["index"]["limits"]["abd"] = {25, -25}; }),
                       "fingers.index.limits.abd");
  expect_hand_rejected(with([](auto& j) { j["fingers"]["index"]["limits"] = 3; }), "fingers.index.limits");
  expect_hand_rejected(with([](auto& j) { j["fingers"]["middle"]["base"][0] = 1e9; }), "fingers.middle.base[0]");
  expect_hand_rejected(nlohmann::json::array(), "top level");
  try {
    parse_hand_json("{\"format\": \"cardboard-hand/1\",\n  \"palm\": [1,,2] }", "hand.json");
    ADD_FAILURE();
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("line 2"), std::string::npos) << e.what();
  }
}

TEST(HandJson, MissingFileNamesTheFile) {
  try {
    read_hand_json("/nonexistent/hand.json");
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/hand.json"), std::string::npos);
  }
}

namespace {

std::string csv_header() {
  std::string h = "frame,tx,ty,s,qw,qx,qy,qz";
  for (const auto& n : kJointColumns) h += "," + std::string(n);
  return h;
}
std::string csv_row(int frame, const std::string& qw = "0") {
  std::string r = std::to_string(frame) + ",320.5,240,1.5," + qw + ",1,0,0";
  for (int i = 0; i < kJoints; ++i) r += "," + std::to_string(i);
  return r;
}
void expect_csv_rejected(const std::string& text, const std::string& needle) {
  try {
    parse_pose_csv(text, "est.csv");
    ADD_FAILURE() << "accepted: " << needle;
  } catch (const FormatError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("est.csv"), std::string::npos) << what;
    EXPECT_NE(what.find(needle), std::string::npos) << what;
  }
}

}  // namespace

TEST(PoseCsv, ParsesColumnsInAnyOrderAndIgnoresExtras) {
  // Columns reversed plus two unknown ones.
  std::string header = "extra1";
  std::vector<std::string> names = {"frame", "tx", "ty", "s", "qw", "qx", "qy", "qz"};
  for (const auto& n : kJointColumns) names.emplace_back(n);
  for (auto it = names.rbegin(); it != names.rend(); ++it) header += "," + *it;
  header += ",status";
  std::string row = "junk";
  for (int i = kJoints - 1; i >= 0; --i) row += "," + std::to_string(i * 2);
  row += ",0,0,0,1,2.0,100,200,7,lost";  // qz qy qx qw s ty tx frame
  const auto recs = parse_pose_csv(header + "\r\n" + row + "\r\n", "x.csv");
  ASSERT_EQ(recs.size(), 1u);
  EXPECT_EQ(recs[0].frame, 7);
  EXPECT_EQ(recs[0].pose.tx, 200);
  EXPECT_EQ(recs[0].pose.ty, 100);
  EXPECT_EQ(recs[0].pose.s, 2);
  EXPECT_EQ(recs[0].joints[3], 6);
  EXPECT_EQ(recs[0].status, "lost");
  EXPECT_TRUE(recs[0].pose.R.isApprox(Eigen::Matrix3d::Identity()));
}

TEST(PoseCsv, WriterRoundTrip) {
  test::TempDir tmp;
  std::vector<PoseRecord> recs(3);
  for (int i = 0; i < 3; ++i) {
    recs[i].frame = i;
    recs[i].pose.R = rotation_from_angles_deg(10.0 * i, 3, -2);
    recs[i].pose.tx = 100 + i;
    recs[i].pose.s = 1.25;
    for (int j = 0; j < kJoints; ++j) recs[i].joints[j] = 0.5 * j - i;
  }
  write_pose_csv(tmp.file("a.csv"), recs);
  const auto back = read_pose_csv(tmp.file("a.csv"));
  ASSERT_EQ(back.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(back[i].frame, i);
    EXPECT_NEAR(back[i].pose.tx, recs[i].pose.tx, 1e-4);
    EXPECT_LT(rotation_angle_between_deg(back[i].pose.R, recs[i].pose.R), 1e-5);
    for (int j = 0; j < kJoints; ++j) EXPECT_NEAR(back[i].joints[j], recs[i].joints[j], 1e-4);
  }
}

TEST(PoseCsv, RejectsMalformed) {
  const std::string h = csv_header();
  expect_csv_rejected("", "empty file");
  expect_csv_rejected("frame,tx\n0,1\n", "required column missing");
  expect_csv_rejected(h + ",tx\n", "duplicate column");
  expect_csv_rejected(h + "\n" + csv_row(0) + ",5\n", "line 2");
  expect_csv_rejected(h + "\n" + csv_row(0, "abc") + "\n", "column qw");
  expect_csv_rejected(h + "\n" + csv_row(0, "nan") + "\n", "not a finite number");
  expect_csv_rejected(h + "\n" + csv_row(0, "0.5") + "\n", "not unit length");
  expect_csv_rejected(h + "\n" + csv_row(1) + "\n" + csv_row(1) + "\n", "strictly increasing");
  expect_csv_rejected(h + "\n" + csv_row(-1) + "\n", "non-negative integer");
  expect_csv_rejected(h + "\n" + csv_row(0) + "\n\n" + csv_row(1) + "\n", "empty line");
  std::string zero_scale = csv_row(0);
  zero_scale.replace(zero_scale.find(",1.5,"), 5, ",0,");
  expect_csv_rejected(h + "\n" + zero_scale + "\n", "column s");
  std::string missing_field = csv_row(0);
  missing_field.resize(missing_field.rfind(','));
  expect_csv_rejected(h + "\n" + missing_field + "\n", "expected 28 fields");
}

TEST(SequenceJson, ParsesAndFormatsFramePaths) {
  const auto spec = parse_sequence_json(
      R"({"format":"handseq/1","frames":"frames/%06d.png","count":200,"fps":30,"hand":"hand.json","init":"init.csv","truth":"truth.csv","x":1})",
      "sequence.json", "/data/seq");
  EXPECT_EQ(spec.count, 200);
  EXPECT_EQ(spec.frame_path(12), "/data/seq/frames/000012.png");
  EXPECT_EQ(spec.path_of(spec.truth), "/data/seq/truth.csv");
  EXPECT_EQ(platform::format_frame_index("img%d_%%.png", 7), "img7_%.png");
  EXPECT_EQ(platform::format_frame_index("%4d", 7), "   7");
  EXPECT_EQ(platform::format_frame_index("%06d", -5), "-00005");
}

TEST(SequenceJson, RejectsMalformed) {
  auto rejected = [](const std::string& text, const std::string& needle) {
    try {
      parse_sequence_json(text, "sequence.json", ".");
      ADD_FAILURE() << "accepted " << text;
    } catch (const FormatError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  const std::string tail = R"("hand":"h.json","init":"i.csv"})";
  rejected(R"({"format":"handseq/2","frames":"f%d.png","count":3,"fps":30,)" + tail, "format");
  rejected(R"({"format":"handseq/1","count":3,"fps":30,)" + tail, "frames");
  rejected(R"({"format":"handseq/1","frames":"f.png","count":3,"fps":30,)" + tail, "frames");
  rejected(R"({"format":"handseq/1","frames":"f%s.png","count":3,"fps":30,)" + tail, "frames");
  rejected(R"({"format":"handseq/1","frames":"f%d%d.png","count":3,"fps":30,)" + tail, "frames");
  rejected(R"({"format":"handseq/1","frames":"f%d.png","count":0,"fps":30,)" + tail, "count");
  rejected(R"({"format":"handseq/1","frames":"f%d.png","count":2.5,"fps":30,)" + tail, "count");
  rejected(R"({"format":"handseq/1","frames":"f%d.png","count":99999999999,"fps":30,)" + tail, "count");
  rejected(R"({"format":"handseq/1","frames":"f%d.png","count":3,"fps":-1,)" + tail, "fps");
  rejected(R"({"format":"handseq/1","frames":"f%d.png","count":3,"fps":30,"init":"i.csv"})", "hand");
  rejected(R"({"format":"handseq/1","frames":"f%d.png","count":3,"fps":30,"hand":"h.json"})", "init");
  rejected(R"({"format":"handseq/1","frames":"f%d.png","count":3,"fps":30,"hand":"","init":"i.csv"})", "hand");
  rejected(R"({"format":"handseq/1","frames":"f%d.png","count":3,"fps":30,"truth":5,)" + tail, "truth");
  rejected("[1,2", "invalid JSON");
}
