// 2-D keypoints against labels (formats.md section 6): the frame,kp,u,v
// reader, the estimate readers (keypoint file, pose CSV, folder of stills), the
// scores with figures worked out by hand, and `handcap eval --labels`.
// Malformed files: the bad-input corpus (test_bad_input_corpus.cpp).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "engine/eval/keypoint_accuracy.hpp"
#include "engine/io/format_error.hpp"
#include "engine/io/keypoint_csv.hpp"
#include "engine/io/pose_csv.hpp"
#include "platform/errors.hpp"
#include "tests/support/test_support.hpp"

namespace handcap {
namespace {

// Labels: 6 points in frames 0, 1, 3, 4 (rows out of order on purpose).
constexpr const char* kLabels =
    "frame,kp,u,v\n"
    "1,4,50,50\n"
    "0,4,100,100\n"
    "0,8,200,200\n"
    "1,8,60,60\n"
    "3,0,10,10\n"
    "4,4,0,0\n";

// Estimate: frame 0 kp 4 at exactly 10 px (6, 8), kp 8 at exactly 20 px
// (12, 16); frame 1 kp 4 exact, kp 8 not predicted; frame 3 not predicted;
// frame 4 kp 4 at 10.001 px. Frame 2 and frame 0 kp 0 are not labelled.
constexpr const char* kEstimate =
    "frame,kp,u,v\n"
    "0,0,1,1\n"
    "0,4,106,108\n"
    "0,8,212,216\n"
    "1,4,50,50\n"
    "2,4,7,7\n"
    "4,4,10.001,0\n";

KeypointScore score_of(const char* labels, const char* estimate) {
  return score_keypoints(parse_keypoint_csv(labels, "labels.csv"), parse_keypoint_csv(estimate, "est.csv"));
}

}  // namespace

TEST(KeypointCsv, ParsesAnyColumnOrderCrlfAndExtraColumnsAndSortsByFrameAndKp) {
  const auto pts = parse_keypoint_csv("note,v,u,kp,frame\r\nx,2.5,-1,8,3\r\ny,4,3,4,3.0\r\nz,6,5,20,0\r\n", "l.csv");
  ASSERT_EQ(pts.size(), 3u);
  EXPECT_EQ(pts[0].frame, 0);
  EXPECT_EQ(pts[0].kp, 20);
  EXPECT_EQ(pts[0].line, 4u);
  EXPECT_EQ(pts[1].frame, 3);
  EXPECT_EQ(pts[1].kp, 4);
  EXPECT_EQ(pts[1].u, 3.0);
  EXPECT_EQ(pts[1].v, 4.0);
  EXPECT_EQ(pts[2].kp, 8);
  EXPECT_EQ(pts[2].u, -1.0);
  EXPECT_EQ(pts[2].v, 2.5);
}

TEST(KeypointCsv, HeaderAloneIsAFileWithNoPointsAndBoundsAreInclusive) {
  EXPECT_TRUE(parse_keypoint_csv("frame,kp,u,v\n", "l.csv").empty());
  const auto pts = parse_keypoint_csv("frame,kp,u,v\n1000000000,20,-1000000,1000000\n0,0,0,0\n", "l.csv");
  ASSERT_EQ(pts.size(), 2u);
  EXPECT_EQ(pts[1].frame, 1000000000);
  EXPECT_EQ(pts[1].kp, 20);
}

TEST(KeypointCsv, DuplicateNamesTheEarliestRepeatedLineAndTheFirst) {
  try {
    parse_keypoint_csv("frame,kp,u,v\n2,1,0,0\n0,4,1,1\n2,1,5,5\n0,4,2,2\n", "l.csv");
    FAIL() << "accepted";
  } catch (const FormatError& e) {
    EXPECT_STREQ(e.what(), "l.csv: line 4: frame 2, kp 1 given twice (first on line 2)");
  }
}

TEST(KeypointCsv, MissingFileIsAnInputErrorNamingIt) {
  test::TempDir tmp;
  try {
    read_keypoint_csv(tmp.file("none.csv"));
    FAIL() << "accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(tmp.file("none.csv") + ": ", 0), 0u) << e.what();
  }
}

TEST(KeypointAccuracy, FiguresWorkedOutByHandWithMissesAndThresholdBoundaries) {
  const KeypointScore s = score_of(kLabels, kEstimate);
  EXPECT_EQ(s.all.labelled, 6);
  EXPECT_EQ(s.all.predicted, 4);
  EXPECT_EQ(s.all.missing(), 2);
  EXPECT_EQ(s.frames_labelled, 4);
  EXPECT_EQ(s.frames_missing, 1);  // frame 3; frame 1 has one of its two points
  // (10 + 20 + 0 + 10.001) / 4
  EXPECT_NEAR(s.all.mean_px(), 10.00025, 1e-9);
  // Within 10: 10 and 0 (exactly 10 counts, 10.001 does not); within 20 also 20 and 10.001.
  EXPECT_EQ(s.all.within10, 2);
  EXPECT_EQ(s.all.within20, 4);
  EXPECT_DOUBLE_EQ(s.all.pck10(), 2.0 / 6.0);
  EXPECT_DOUBLE_EQ(s.all.pck20(), 4.0 / 6.0);

  const KeypointCounts& thumb = s.per_kp[4];
  EXPECT_EQ(thumb.labelled, 3);
  EXPECT_EQ(thumb.predicted, 3);
  EXPECT_NEAR(thumb.mean_px(), 20.001 / 3.0, 1e-9);
  EXPECT_DOUBLE_EQ(thumb.pck10(), 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(thumb.pck20(), 1.0);
  const KeypointCounts& index = s.per_kp[8];
  EXPECT_EQ(index.labelled, 2);
  EXPECT_EQ(index.predicted, 1);
  EXPECT_DOUBLE_EQ(index.mean_px(), 20.0);
  EXPECT_DOUBLE_EQ(index.pck10(), 0.0);
  EXPECT_DOUBLE_EQ(index.pck20(), 0.5);
  const KeypointCounts& wrist = s.per_kp[0];
  EXPECT_EQ(wrist.labelled, 1);
  EXPECT_EQ(wrist.predicted, 0);
  EXPECT_TRUE(std::isnan(wrist.mean_px()));
  EXPECT_DOUBLE_EQ(wrist.pck20(), 0.0);
  EXPECT_EQ(s.per_kp[12].labelled, 0);
}

TEST(KeypointAccuracy, NothingPredictedAndNothingLabelledAreUndefinedNotZero) {
  const KeypointScore none = score_of(kLabels, "frame,kp,u,v\n");
  EXPECT_EQ(none.all.labelled, 6);
  EXPECT_EQ(none.all.predicted, 0);
  EXPECT_EQ(none.frames_missing, 4);
  EXPECT_TRUE(std::isnan(none.all.mean_px()));
  EXPECT_DOUBLE_EQ(none.all.pck20(), 0.0);
  const KeypointScore empty = score_of("frame,kp,u,v\n", kEstimate);
  EXPECT_EQ(empty.all.labelled, 0);
  EXPECT_EQ(empty.frames_labelled, 0);
  EXPECT_TRUE(std::isnan(empty.all.pck10()));
  const auto j = nlohmann::json::parse(keypoint_score_json(empty));
  EXPECT_TRUE(j["pck10"].is_null());
  EXPECT_TRUE(j["overall_mean_px"].is_null());
}

TEST(KeypointAccuracy, PoseCsvCountsOnlyTrackedRowsWithKeypoints) {
  test::TempDir tmp;
  PoseCsvWriter w;
  PoseCsvWriter::Columns cols;
  cols.keypoints = cols.status = true;
  w.open(tmp.file("est.csv"), cols);
  std::array<Eigen::Vector2d, kKeypoints> kp;
  for (int k = 0; k < kKeypoints; ++k) kp[k] = Eigen::Vector2d(100.0 + k, 200.0 - k);
  PoseRecord r;
  r.frame = 0;
  r.status = "ok";
  w.write(r, &kp);
  r.frame = 1;
  r.status = "lost";  // keypoints of a held pose: not an observation
  w.write(r, &kp);
  r.frame = 2;
  r.status = "ok";
  w.write(r, nullptr);  // empty keypoint columns
  r.frame = 3;
  w.write(r, &kp);
  ASSERT_TRUE(w.close());
  const auto rows = read_pose_csv(tmp.file("est.csv"));
  ASSERT_EQ(rows.size(), 4u);
  ASSERT_TRUE(rows[0].keypoints.has_value());
  EXPECT_NEAR((*rows[0].keypoints)[20].x(), 120.0, 1e-9);
  EXPECT_FALSE(rows[2].keypoints.has_value());

  const auto pts = read_keypoint_estimate(tmp.file("est.csv"));
  ASSERT_EQ(pts.size(), 2u * kKeypoints);
  EXPECT_EQ(pts.front().frame, 0);
  EXPECT_EQ(pts.back().frame, 3);
  EXPECT_EQ(pts.back().kp, 20);
  EXPECT_NEAR(pts.back().v, 180.0, 1e-9);

  const auto labels = parse_keypoint_csv("frame,kp,u,v\n0,4,104,196\n1,4,104,196\n2,4,104,196\n3,4,110,196\n", "l.csv");
  const KeypointScore s = score_keypoints(labels, pts);
  EXPECT_EQ(s.all.predicted, 2);
  EXPECT_EQ(s.frames_missing, 2);
  EXPECT_NEAR(s.all.mean_px(), 3.0, 1e-9);  // (0 + 6) / 2
}

TEST(KeypointAccuracy, FolderOfStillsTakesTheImageIndexFromEachFileName) {
  test::TempDir tmp;
  // Image 0: a keypoint file; image 2: a one-row pose CSV; image 1: nothing.
  test::write_file(tmp.file("000000.csv"), "frame,kp,u,v\n0,4,13,14\n0,8,1,1\n");
  {
    PoseCsvWriter w;
    PoseCsvWriter::Columns cols;
    cols.keypoints = true;
    w.open(tmp.file("000002.csv"), cols);
    std::array<Eigen::Vector2d, kKeypoints> kp;
    kp.fill(Eigen::Vector2d(50, 50));
    w.write(PoseRecord{}, &kp);
    ASSERT_TRUE(w.close());
  }
  test::write_file(tmp.file("notes.txt"), "not an estimate");
  test::write_file(tmp.file("run.csv"), "not named by an index");
  const auto pts = read_keypoint_estimate(tmp.path());
  ASSERT_EQ(pts.size(), 2u + kKeypoints);
  EXPECT_EQ(pts[0].frame, 0);
  EXPECT_EQ(pts[2].frame, 2);

  const auto labels = parse_keypoint_csv("frame,kp,u,v\n0,4,10,10\n1,4,10,10\n2,4,50,70\n", "l.csv");
  const KeypointScore s = score_keypoints(labels, pts);
  EXPECT_EQ(s.all.predicted, 2);
  EXPECT_EQ(s.frames_missing, 1);
  EXPECT_DOUBLE_EQ(s.all.mean_px(), 12.5);  // (5 + 20) / 2
  EXPECT_EQ(s.all.within20, 2);
  EXPECT_EQ(s.all.within10, 1);

  // A still's estimate with another frame than 0 is refused, naming the file and line.
  test::write_file(tmp.file("000001.csv"), "frame,kp,u,v\n0,4,1,1\n3,4,1,1\n");
  try {
    read_keypoint_estimate(tmp.path());
    FAIL() << "accepted";
  } catch (const FormatError& e) {
    EXPECT_STREQ(e.what(), (tmp.file("000001.csv") + ": line 3: frame 3: a still's estimate holds frame 0 only").c_str());
  }
}

TEST(KeypointAccuracy, FolderWithoutAnIndexedFileIsRefused) {
  test::TempDir tmp;
  test::write_file(tmp.file("est.csv"), "frame,kp,u,v\n");
  EXPECT_THROW(read_keypoint_estimate(tmp.path()), FormatError);
}

TEST(CliEval, LabelsGiveTheTableAndTheJsonOfTheHandWorkedFigures) {
  test::TempDir tmp;
  test::write_file(tmp.file("labels.csv"), kLabels);
  test::write_file(tmp.file("est.csv"), kEstimate);
  const std::string args = "eval --labels '" + tmp.file("labels.csv") + "' '" + tmp.file("est.csv") + "'";
  std::string out, err;
  ASSERT_EQ(test::run_handcap(args, &out, &err), exit_code::kOk) << err;
  EXPECT_NE(out.find("6 labelled points in 4 frames"), std::string::npos) << out;
  EXPECT_NE(out.find("thumb_tip           3         3     6.67   0.667   1.000"), std::string::npos) << out;
  EXPECT_NE(out.find("index_tip           2         1    20.00   0.000   0.500"), std::string::npos) << out;
  EXPECT_NE(out.find("wrist               1         0        -   0.000   0.000"), std::string::npos) << out;
  EXPECT_NE(out.find("all                 6         4    10.00   0.333   0.667"), std::string::npos) << out;
  EXPECT_NE(out.find("not predicted: 2 of 6 labelled points, 1 of 4 labelled frames"), std::string::npos) << out;
  EXPECT_TRUE(err.empty()) << err;

  ASSERT_EQ(test::run_handcap(args + " --json", &out, &err), exit_code::kOk) << err;
  const auto j = nlohmann::json::parse(out);
  EXPECT_EQ(j["n_labelled"], 6);
  EXPECT_EQ(j["n_predicted_missing"], 2);
  EXPECT_EQ(j["n_frames_labelled"], 4);
  EXPECT_EQ(j["n_frames_missing"], 1);
  EXPECT_NEAR(j["overall_mean_px"].get<double>(), 10.00025, 1e-9);
  EXPECT_NEAR(j["pck10"].get<double>(), 1.0 / 3.0, 1e-12);
  EXPECT_NEAR(j["pck20"].get<double>(), 2.0 / 3.0, 1e-12);
  EXPECT_EQ(j["per_keypoint"]["8"]["name"], "index_tip");
  EXPECT_NEAR(j["per_keypoint"]["8"]["mean_px"].get<double>(), 20.0, 1e-12);
  EXPECT_TRUE(j["per_keypoint"]["0"]["mean_px"].is_null());
}

TEST(CliEval, LabelsWithTwoFilesOrWithPoseOnlyOptionsAreUsageErrors) {
  test::TempDir tmp;
  test::write_file(tmp.file("labels.csv"), kLabels);
  const std::string labels = " --labels '" + tmp.file("labels.csv") + "' ";
  const std::string est = "'" + tmp.file("labels.csv") + "'";
  std::string err;
  EXPECT_EQ(test::run_handcap("eval" + labels + est + " " + est, nullptr, &err), exit_code::kUsage) << err;
  EXPECT_EQ(test::run_handcap("eval" + labels + est + " --plots " + tmp.file("p"), nullptr, &err), exit_code::kUsage)
      << err;
  EXPECT_EQ(test::run_handcap("eval" + labels, nullptr, &err), exit_code::kUsage) << err;
  EXPECT_EQ(test::run_handcap("eval " + est, nullptr, &err), exit_code::kUsage) << err;  // TRUTH alone
  EXPECT_FALSE(std::filesystem::exists(tmp.file("p")));
}

}  // namespace handcap
