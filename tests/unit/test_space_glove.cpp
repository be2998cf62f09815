// Glove readers and the mapping of the 23 CyberGlove angles onto the 20 model
// joints (docs/configuration-space.md): every column, both file formats, the
// sign conventions on postures taken from the recordings, the neutral
// reference, clamping, and rejection of malformed files. In-test samples
// only: the real recordings are not available to users or CI.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <sstream>
#include <string>

#include "engine/io/format_error.hpp"
#include "engine/space/glove_data.hpp"
#include "tests/support/test_support.hpp"

using namespace handcap;
using namespace handcap::space;

namespace {

constexpr double kRad = 0.5;  // the test value put into one column
const double kDeg = kRad * 180.0 / std::numbers::pi;

// The documented mapping, written out independently of the code's table:
// glove column -> (model joint, sign); joint -1 feeds no joint.
struct Expected {
  int joint;
  double sign;
};
const std::array<Expected, kGloveAngles> kExpected = {{
    {joint_index(kThumb, kFlex1), -1}, {joint_index(kThumb, kFlex2), -1},  // T_Rot, T_MCP
    {joint_index(kThumb, kFlex3), -1}, {joint_index(kThumb, kAbd), +1},    // T_IP, T_ABD
    {joint_index(kIndex, kFlex1), -1}, {joint_index(kIndex, kFlex2), -1},  // I_MCP, I_PIP
    {joint_index(kIndex, kFlex3), -1}, {joint_index(kIndex, kAbd), -1},    // I_DIP, I_ABD
    {joint_index(kMiddle, kFlex1), -1}, {joint_index(kMiddle, kFlex2), -1},
    {joint_index(kMiddle, kFlex3), -1}, {-1, 0},                           // M_ABD: middle is the reference
    {joint_index(kRing, kFlex1), -1}, {joint_index(kRing, kFlex2), -1},
    {joint_index(kRing, kFlex3), -1}, {joint_index(kRing, kAbd), -1},
    {joint_index(kLittle, kFlex1), -1}, {joint_index(kLittle, kFlex2), -1},
    {joint_index(kLittle, kFlex3), -1}, {joint_index(kLittle, kAbd), -1},
    {-1, 0}, {-1, 0}, {-1, 0},  // palm arch, wrist pitch, wrist yaw: not in the model
}};

std::string west_hogan_header() {
  std::string h = "subject,object,t_s";
  for (const auto& n : kGloveColumnNames) h += "," + std::string(n);
  return h + "\n";
}

std::string west_hogan_row(int subject, const GloveAngles& a) {
  std::ostringstream s;
  s.precision(17);
  s << subject << ",1,4.000";
  for (const double v : a) s << "," << v;
  s << "\n";
  return s.str();
}

std::string graspdb14_row(const GloveAngles& a) {
  std::ostringstream s;
  s.precision(17);
  s << "2014 11 28 08 33 09.90100 1";
  for (const double v : a) s << " " << v;
  s << " \n";  // the recordings end lines with a space
  return s.str();
}

GloveAngles one_column(int column, double value) {
  GloveAngles a{};
  a[static_cast<size_t>(column)] = value;
  return a;
}

void expect_only(const JointAngles& j, const Expected& e, const std::string& what) {
  for (int k = 0; k < kJoints; ++k) {
    const double want = k == e.joint ? e.sign * kDeg : 0.0;
    EXPECT_NEAR(j[static_cast<size_t>(k)], want, 1e-9) << what << " -> " << kJointColumns[static_cast<size_t>(k)];
  }
}

GloveAngles degrees_to_angles(const std::array<double, kGloveAngles>& deg) {
  GloveAngles a{};
  for (size_t c = 0; c < a.size(); ++c) a[c] = deg[c] * std::numbers::pi / 180.0;
  return a;
}

template <typename Fn>
void expect_format_error(Fn&& fn, const std::vector<std::string>& needles) {
  try {
    fn();
    ADD_FAILURE() << "accepted input that should fail: " << needles.back();
  } catch (const FormatError& e) {
    const std::string what = e.what();
    for (const auto& n : needles) EXPECT_NE(what.find(n), std::string::npos) << what << " (wanted \"" << n << "\")";
    EXPECT_EQ(what.find('\n'), std::string::npos) << "one line: " << what;
  }
}

}  // namespace

TEST(GloveMapping, EachWestHoganColumnFeedsItsJoint) {
  for (int c = 0; c < kGloveAngles; ++c) {
    GloveSamples s;
    parse_west_hogan_csv(west_hogan_header() + west_hogan_row(3, one_column(c, kRad)), "wh.csv", s);
    ASSERT_EQ(s.size(), 1u);
    expect_only(s.joints[0], kExpected[static_cast<size_t>(c)], std::string(kGloveColumnNames[static_cast<size_t>(c)]));
  }
}

TEST(GloveMapping, EachGraspDb14ColumnFeedsItsJoint) {
  for (int c = 0; c < kGloveAngles; ++c) {
    GloveSamples s;
    parse_graspdb14_txt(graspdb14_row(one_column(c, kRad)), "g.txt", "su01", s);
    ASSERT_EQ(s.size(), 1u);
    expect_only(s.joints[0], kExpected[static_cast<size_t>(c)], std::string(kGloveColumnNames[static_cast<size_t>(c)]));
  }
}

TEST(GloveMapping, TableMatchesDocumentedMapping) {
  const auto& table = glove_joint_sources();
  for (int j = 0; j < kJoints; ++j) {
    const JointSource& src = table[static_cast<size_t>(j)];
    if (src.column < 0) {
      EXPECT_EQ(j, joint_index(kMiddle, kAbd)) << "only the middle abduction is fixed";
      continue;
    }
    EXPECT_EQ(kExpected[static_cast<size_t>(src.column)].joint, j) << kJointColumns[static_cast<size_t>(j)];
    EXPECT_EQ(kExpected[static_cast<size_t>(src.column)].sign, src.sign) << kJointColumns[static_cast<size_t>(j)];
  }
}

// Postures from the GraspDB14 calibration stream (degrees, 23 columns): the
// fist, the flat hand with fingers together, and the flat hand spread.
constexpr std::array<double, kGloveAngles> kFist = {-109, -12, -36, 9, -80, -135, -78, 6, -88, -135, -79, -1,
                                                    -71,  -137, -82, -3, -95, -159, -113, -6, -6, -4, -2};
constexpr std::array<double, kGloveAngles> kFlatTogether = {-33, -7, -2, -31, -3, 1, 0, 19, -11, -3, 0, -3,
                                                            -8,  3,  1,  -14, -10, 0, 0, -24, -20, -17, 4};
constexpr std::array<double, kGloveAngles> kFlatSpread = {-25, 1, 6, -15, 9, -6, -1, -6, 26, -4, -1, -4,
                                                          22,  -1, 0, 15, 5, 13, 3, 35, -23, -17, 6};

TEST(GloveMapping, CurledGraspGivesPositiveFlexion) {
  const JointAngles fist = glove_to_joints(degrees_to_angles(kFist));
  for (int f = 0; f < kFingers; ++f)
    for (const int slot : {kFlex1, kFlex2, kFlex3})
      EXPECT_GT(fist[joint_index(f, slot)], 10.0) << kJointColumns[static_cast<size_t>(joint_index(f, slot))];
  // and the flat hand is near zero flexion for the four fingers
  const JointAngles flat = glove_to_joints(degrees_to_angles(kFlatTogether));
  for (int f = kIndex; f <= kLittle; ++f) EXPECT_LT(std::abs(flat[joint_index(f, kFlex2)]), 10.0);
}

TEST(GloveMapping, SpreadingTurnsIndexTowardThumbAndRingLittleAway) {
  const JointAngles together = glove_to_joints(degrees_to_angles(kFlatTogether));
  const JointAngles spread = glove_to_joints(degrees_to_angles(kFlatSpread));
  // formats.md: positive abduction turns a finger toward +x, the thumb side of a right hand.
  EXPECT_GT(spread[joint_index(kIndex, kAbd)] - together[joint_index(kIndex, kAbd)], 15.0);
  EXPECT_LT(spread[joint_index(kRing, kAbd)] - together[joint_index(kRing, kAbd)], -15.0);
  EXPECT_LT(spread[joint_index(kLittle, kAbd)] - together[joint_index(kLittle, kAbd)], -40.0);
  EXPECT_GT(spread[joint_index(kThumb, kAbd)] - together[joint_index(kThumb, kAbd)], 10.0);  // thumb away from the index
  EXPECT_EQ(spread[joint_index(kMiddle, kAbd)], 0.0);
}

TEST(GloveReader, WestHoganSubjectsAndHeaderOrder) {
  // Columns found by name: a shuffled header reads the same.
  std::string header = "T_Rot,subject";
  for (int c = 1; c < kGloveAngles; ++c) header += "," + std::string(kGloveColumnNames[static_cast<size_t>(c)]);
  std::string text = header + "\n";
  for (const int subject : {2, 5, 2}) {
    text += std::to_string(-0.5);  // T_Rot
    text += "," + std::to_string(subject);
    for (int c = 1; c < kGloveAngles; ++c) text += ",0";
    text += "\n";
  }
  GloveSamples s;
  parse_west_hogan_csv(text, "wh.csv", s);
  ASSERT_EQ(s.size(), 3u);
  ASSERT_EQ(s.subjects.size(), 2u);
  EXPECT_EQ(s.subjects[0], "wh-s2");
  EXPECT_EQ(s.subjects[1], "wh-s5");
  EXPECT_EQ(s.subject[0], 0);
  EXPECT_EQ(s.subject[1], 1);
  EXPECT_EQ(s.subject[2], 0);
  EXPECT_NEAR(s.joints[1][joint_index(kThumb, kFlex1)], kDeg, 1e-9);
  EXPECT_EQ(s.count(GloveDataset::kWestHogan), 3u);
}

TEST(GloveReader, GraspDb14SubjectFromFileName) {
  EXPECT_EQ(graspdb14_subject("/data/graspdb14/raw/vt_10_ex01-rad-003-grasp-su04.txt"), "su04");
  EXPECT_EQ(graspdb14_subject("00_calib-rad-su01.txt"), "su01");
  expect_format_error([] { graspdb14_subject("/x/recording.txt"); }, {"/x/recording.txt", "suNN"});
  GloveSamples s;
  parse_graspdb14_txt(graspdb14_row({}) + graspdb14_row({}), "a.txt", "su04", s);
  parse_graspdb14_txt(graspdb14_row({}), "b.txt", "su01", s);
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s.subjects, (std::vector<std::string>{"gdb-su04", "gdb-su01"}));
  EXPECT_EQ(s.subject[2], 1);
  EXPECT_EQ(s.subject_dataset[0], GloveDataset::kGraspDb14);
}

TEST(GloveReader, BothFormatsGiveTheSameJoints) {
  const GloveAngles a = degrees_to_angles(kFist);
  GloveSamples wh, gdb;
  parse_west_hogan_csv(west_hogan_header() + west_hogan_row(1, a), "wh.csv", wh);
  parse_graspdb14_txt(graspdb14_row(a), "g.txt", "su01", gdb);
  for (int k = 0; k < kJoints; ++k) EXPECT_NEAR(wh.joints[0][static_cast<size_t>(k)], gdb.joints[0][static_cast<size_t>(k)], 1e-12);
}

TEST(GloveReader, RejectsMalformedWestHogan) {
  const std::string good = west_hogan_header() + west_hogan_row(1, {});
  auto parse = [](const std::string& text) {
    GloveSamples s;
    parse_west_hogan_csv(text, "wh.csv", s);
  };
  std::string no_col = good;
  no_col.replace(no_col.find(",L_ABD"), 6, ",L_XXX");
  expect_format_error([&] { parse(no_col); }, {"wh.csv", "line 1", "L_ABD"});
  expect_format_error([&] { parse("object,t_s\n1,2\n"); }, {"wh.csv", "line 1", "subject"});
  expect_format_error([&] { parse(west_hogan_header() + "1,1,4.0,0.1\n"); }, {"wh.csv", "line 2", "expected 26 fields, got 4"});
  std::string nan_row = west_hogan_row(1, {});
  nan_row.replace(nan_row.find(",0,0,0"), 6, ",0,abc,0");
  expect_format_error([&] { parse(west_hogan_header() + nan_row); }, {"wh.csv", "line 2", "column", "not a number"});
  expect_format_error([&] { parse(west_hogan_header() + west_hogan_row(1, one_column(kGloveIndexPip, -85.0))); },
                      {"wh.csv", "line 2", "column I_PIP", "radians"});
  expect_format_error([&] { parse(west_hogan_header() + "x" + west_hogan_row(1, {})); }, {"line 2", "column subject"});
  expect_format_error([&] { parse(good + "\n" + west_hogan_row(1, {})); }, {"wh.csv", "line 3", "empty line"});
  expect_format_error([&] { parse(""); }, {"wh.csv", "empty file"});
  parse(good + "\n\n");  // trailing blank lines are fine
}

TEST(GloveReader, RejectsMalformedGraspDb14) {
  auto parse = [](const std::string& text) {
    GloveSamples s;
    parse_graspdb14_txt(text, "g.txt", "su01", s);
  };
  expect_format_error([&] { parse(graspdb14_row({}) + "2014 11 28 08 33 09.9 1 0.1 0.2\n"); },
                      {"g.txt", "line 2", "expected 30 fields", "got 9"});
  std::string bad_time = graspdb14_row({});
  bad_time.replace(0, 4, "20x4");
  expect_format_error([&] { parse(bad_time); }, {"g.txt", "line 1", "column year", "not a number"});
  expect_format_error([&] { parse(graspdb14_row(one_column(kGloveRingAbd, 30.0))); }, {"line 1", "column R_ABD", "radians"});
  expect_format_error([&] { parse("\n"); }, {"g.txt", "no samples"});
}

TEST(GloveReader, ClassifiesAndSkipsFiles) {
  test::TempDir dir;
  const std::string wh = dir.file("r2g.csv"), rec = dir.file("vt_01_ex01-rad-002-grasp-su01.txt"),
                    calib = dir.file("00_calib-rad-su02.txt"), annot = dir.file("vt_01_ex01-grasp-su01_annot-.txt"),
                    other = dir.file("notes.md");
  test::write_file(wh, west_hogan_header() + west_hogan_row(1, {}) + west_hogan_row(2, {}));
  test::write_file(rec, graspdb14_row({}) + graspdb14_row({}) + graspdb14_row({}));
  test::write_file(calib, graspdb14_row({}));
  test::write_file(annot, "# interval   annotation\n   1   24    .rest\n");
  test::write_file(other, "hello\n");
  EXPECT_EQ(classify_glove_file(annot, "# interval"), GloveFileKind::kGraspDb14Annotation);
  expect_format_error([&] { classify_glove_file(other, "hello"); }, {"notes.md", "unknown glove file type"});

  std::vector<GloveFileSummary> summary;
  const GloveSamples s = read_glove_files({wh, rec, calib, annot}, {}, &summary);
  EXPECT_EQ(s.size(), 5u);
  ASSERT_EQ(summary.size(), 4u);
  EXPECT_TRUE(summary[0].used);
  EXPECT_EQ(summary[1].samples, 3u);
  EXPECT_FALSE(summary[2].used);
  EXPECT_EQ(summary[2].kind, GloveFileKind::kGraspDb14Calibration);
  EXPECT_FALSE(summary[3].used);
  EXPECT_EQ(s.subjects, (std::vector<std::string>{"wh-s1", "wh-s2", "gdb-su01"}));

  GloveReadOptions with_calib;
  with_calib.include_calibration = true;
  EXPECT_EQ(read_glove_files({wh, rec, calib, annot}, with_calib).size(), 6u);
  expect_format_error([&] { read_glove_files({dir.file("missing.csv")}, {}); }, {"missing.csv"});
}

TEST(GloveNeutral, SubtractsEachSubjectsOpenHand) {
  // Two subjects with different glove offsets on the thumb rotation and the
  // index abduction; 100 samples each, the first 10 open (no finger flexion).
  GloveSamples s;
  const int a = s.subject_index("wh-s1", GloveDataset::kWestHogan);
  const int b = s.subject_index("wh-s2", GloveDataset::kWestHogan);
  for (const int subj : {a, b}) {
    const double offset = subj == a ? 30.0 : -50.0;
    for (int k = 0; k < 100; ++k) {
      JointAngles j{};
      const double flex = k < 10 ? 0.0 : 20.0 + k * 0.5;
      for (int f = kIndex; f <= kLittle; ++f) j[joint_index(f, kFlex1)] = j[joint_index(f, kFlex2)] = flex;
      j[joint_index(kThumb, kFlex1)] = offset + (k < 10 ? 0.0 : 40.0);
      j[joint_index(kIndex, kAbd)] = offset / 2 + (k < 10 ? 0.0 : -5.0);
      s.joints.push_back(j);
      s.subject.push_back(subj);
    }
  }
  GloveSamples glove_only = s, all = s;
  const auto neutrals = reference_to_neutral(s, NeutralMode::kThumbAndAbduction, 0.1);
  EXPECT_NEAR(neutrals[static_cast<size_t>(a)][joint_index(kThumb, kFlex1)], 30.0, 1e-12);
  EXPECT_NEAR(neutrals[static_cast<size_t>(b)][joint_index(kThumb, kFlex1)], -50.0, 1e-12);
  EXPECT_NEAR(neutrals[static_cast<size_t>(b)][joint_index(kIndex, kAbd)], -25.0, 1e-12);
  EXPECT_EQ(neutrals[static_cast<size_t>(a)][joint_index(kIndex, kFlex1)], 0.0) << "flexion keeps the glove's zero";
  for (size_t k = 0; k < s.size(); ++k) {
    const bool open = (k % 100) < 10;
    EXPECT_NEAR(s.joints[k][joint_index(kThumb, kFlex1)], open ? 0.0 : 40.0, 1e-12);
    EXPECT_NEAR(s.joints[k][joint_index(kIndex, kAbd)], open ? 0.0 : -5.0, 1e-12);
    EXPECT_EQ(s.joints[k][joint_index(kIndex, kFlex2)], glove_only.joints[k][joint_index(kIndex, kFlex2)]);
  }
  reference_to_neutral(glove_only, NeutralMode::kGlove, 0.1);
  EXPECT_EQ(glove_only.joints, all.joints) << "glove mode changes nothing";
  const auto all_neutrals = reference_to_neutral(all, NeutralMode::kAll, 0.1);
  EXPECT_EQ(all_neutrals[0][joint_index(kIndex, kFlex2)], 0.0);  // the open samples are at 0 already
  EXPECT_NEAR(all.joints[0][joint_index(kThumb, kFlex1)], 0.0, 1e-12);
}

TEST(GloveNeutral, ClampsToModelLimits) {
  GloveSamples s;
  s.subject_index("wh-s1", GloveDataset::kWestHogan);
  JointAngles j{};
  j[joint_index(kRing, kFlex1)] = 130.0;   // limit 90
  j[joint_index(kIndex, kFlex2)] = -8.0;   // limit 0
  j[joint_index(kThumb, kAbd)] = 10.0;     // within
  s.joints.push_back(j);
  s.subject.push_back(0);
  EXPECT_EQ(clamp_to_model_limits(s, default_hand_model()), 2u);
  EXPECT_EQ(s.joints[0][joint_index(kRing, kFlex1)], 90.0);
  EXPECT_EQ(s.joints[0][joint_index(kIndex, kFlex2)], 0.0);
  EXPECT_EQ(s.joints[0][joint_index(kThumb, kAbd)], 10.0);
  EXPECT_TRUE(within_limits(default_hand_model(), s.joints[0]));
}
