// space.json ("handcap-space/1"): round trips, rejection of malformed files
// with the field named, the shipped default space, and `handcap learn-space`
// end to end on a small synthetic glove file.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <random>

#include <nlohmann/json.hpp>

#include "engine/data/embedded.hpp"
#include "engine/io/format_error.hpp"
#include "engine/space/configuration_space.hpp"
#include "engine/space/glove_data.hpp"
#include "engine/space/space_learning.hpp"
#include "tests/support/test_support.hpp"
#include "tests/unit/test_space_common.hpp"

using namespace handcap;
using namespace handcap::space;

namespace {

const ConfigurationSpace& synthetic_space() {
  static const ConfigurationSpace s = [] {
    LearnOptions o;
    o.dim = 5;
    return learn_space(test::synthetic_hand_samples(3000, 21), o, default_hand_model(),
                       R"({"date": "2000-01-01", "command": "test"})")
        .space;
  }();
  return s;
}

void expect_space_rejected(const nlohmann::json& j, const std::string& needle) {
  try {
    parse_space_json(j.dump(), "space.json");
    ADD_FAILURE() << "accepted: " << needle;
  } catch (const FormatError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("space.json"), std::string::npos) << what;
    EXPECT_NE(what.find(needle), std::string::npos) << what << " (wanted \"" << needle << "\")";
    EXPECT_EQ(what.find('\n'), std::string::npos) << "one line: " << what;
  }
}

}  // namespace

TEST(SpaceJson, RoundTripIsExact) {
  const ConfigurationSpace& a = synthetic_space();
  const std::string text = space_json_string(a);
  const ConfigurationSpace b = parse_space_json(text, "a.json");
  EXPECT_EQ(space_json_string(b), text);
  EXPECT_EQ(b.dim(), a.dim());
  EXPECT_EQ(b.mean(), a.mean());
  EXPECT_EQ(b.axes(), a.axes());
  EXPECT_EQ(b.variances(), a.variances());
  EXPECT_EQ(b.dip_pip_ratio(), a.dip_pip_ratio());
  ASSERT_EQ(b.basis().size(), a.basis().size());
  for (size_t k = 0; k < a.basis().size(); ++k) {
    EXPECT_EQ(b.basis()[k].name, a.basis()[k].name);
    EXPECT_EQ(b.basis()[k].curled_mask, a.basis()[k].curled_mask);
    EXPECT_EQ(b.basis()[k].joints, a.basis()[k].joints);
    EXPECT_EQ(b.basis()[k].x, a.basis()[k].x);
  }
  EXPECT_EQ(b.manifolds(), a.manifolds());
  EXPECT_EQ(nlohmann::json::parse(b.provenance())["command"], "test");
  // Every number array on one line: the file stays readable.
  const nlohmann::json j = nlohmann::json::parse(text);
  EXPECT_EQ(j["format"], "handcap-space/1");
  EXPECT_EQ(j["manifolds"], "all-pairs");
  EXPECT_EQ(j["joints"][9], "middle_mcp_abd");
}

TEST(SpaceJson, ExplicitManifoldsRoundTrip) {
  nlohmann::json j = nlohmann::json::parse(space_json_string(synthetic_space()));
  j["manifolds"] = {{0, 1}, {5, 2}, {27, 3}};
  const ConfigurationSpace s = parse_space_json(j.dump(), "m.json");
  EXPECT_EQ(s.manifolds(), (std::vector<std::pair<int, int>>{{0, 1}, {5, 2}, {27, 3}}));
  const ConfigurationSpace again = parse_space_json(space_json_string(s), "again.json");
  EXPECT_EQ(again.manifolds(), s.manifolds());
  j.erase("manifolds");  // omitted: every pair
  EXPECT_EQ(parse_space_json(j.dump(), "m.json").manifolds().size(), 378u);
}

TEST(SpaceJson, ParseErrorsNameTheField) {
  const nlohmann::json good = nlohmann::json::parse(space_json_string(synthetic_space()));
  auto with = [&](auto&& edit) {
    nlohmann::json j = good;
    edit(j);
    return j;
  };
  expect_space_rejected(with([](auto& j) { j["format"] = "handcap-space/2"; }), "format");
  expect_space_rejected(with([](auto& j) { j.erase("mean"); }), "mean: missing");
  expect_space_rejected(with([](auto& j) { j["dim"] = 13; }), "dim: out of range");
  expect_space_rejected(with([](auto& j) { j["dim"] = 4; }), "axes: must have 4 elements");
  expect_space_rejected(with([](auto& j) { j["mean"][3] = "x"; }), "mean[3]: must be a number");
  expect_space_rejected(with([](auto& j) { j["axes"][1][0] = 0.5; }), "axes[1]");
  expect_space_rejected(with([](auto& j) { j["axes"][2].erase(0); }), "axes[2]: must have 20 elements");
  expect_space_rejected(with([](auto& j) { j["variances"] = {1, 2}; }), "variances: must have 5 elements");
  expect_space_rejected(with([](auto& j) { j["variance_kept"] = 1.5; }), "variance_kept: out of range");
  expect_space_rejected(with([](auto& j) { j.erase("dip_pip_ratio"); }), "dip_pip_ratio: missing");
  expect_space_rejected(with([](auto& j) { j["basis"][2]["mask"] = j["basis"][1]["mask"]; }), "basis[2].mask: repeats");
  expect_space_rejected(with([](auto& j) { j["basis"][3]["mask"] = 32; }), "basis[3].mask: out of range");
  expect_space_rejected(with([](auto& j) { j["basis"][4]["x"][0] = 99.0; }), "basis[4].x: does not match the projection");
  expect_space_rejected(with([](auto& j) { j["basis"][4]["joints"].erase(0); }), "basis[4].joints: must have 20 elements");
  expect_space_rejected(with([](auto& j) { j["basis"][0].erase("name"); }), "basis[0].name: missing");
  expect_space_rejected(with([](auto& j) { j["basis"] = nlohmann::json::array(); }), "basis: must have 2 to 32");
  expect_space_rejected(with([](auto& j) { j["manifolds"] = {{0, 28}}; }), "manifolds[0][1]: out of range");
  expect_space_rejected(with([](auto& j) { j["manifolds"] = {{3, 3}}; }), "manifolds[0]: must join two different");
  expect_space_rejected(with([](auto& j) { j["manifolds"] = "some"; }), "manifolds: must be \"all-pairs\"");
  expect_space_rejected(with([](auto& j) { j["joints"][0] = "thumb_flex"; }), "joints[0]");
  expect_space_rejected(with([](auto& j) { j["provenance"] = 3; }), "provenance: must be an object");
  try {
    parse_space_json("{\"format\": ", "broken.json");
    ADD_FAILURE();
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("broken.json: line 1"), std::string::npos) << e.what();
  }
  test::TempDir dir;
  EXPECT_THROW(read_space_json(dir.file("none.json")), FormatError);
}

TEST(SpaceJson, DefaultSpaceIsTheShippedFile) {
  const ConfigurationSpace& s = default_space();
  EXPECT_EQ(&s, &default_space()) << "parsed once";
  EXPECT_EQ(s.basis().size(), 28u);
  EXPECT_EQ(s.manifolds().size(), 378u);
  EXPECT_GE(s.dim(), 5);
  EXPECT_LE(s.dim(), kMaxDim);
  EXPECT_GT(s.variance_kept(), 0.9);
  const nlohmann::json prov = nlohmann::json::parse(s.provenance());
  const std::string text = prov.dump();
  EXPECT_NE(text.find("10.5281/zenodo.14532969"), std::string::npos);
  EXPECT_NE(text.find("ltaquet/CyberGloveDataProcessing"), std::string::npos);
  EXPECT_GT(prov["samples"].get<int>(), 30000);
  EXPECT_TRUE(prov.contains("date"));
  EXPECT_TRUE(prov.contains("command"));
  EXPECT_EQ(space_json_string(parse_space_json(embedded::space_json(), "shipped")), space_json_string(s));
}

TEST(LearnSpaceCommand, LearnsWritesReportsAndPlots) {
  // Two synthetic subjects in the West & Hogan format (radians, glove signs:
  // flexion negative, finger abduction growing toward the little finger).
  test::TempDir dir;
  std::string csv = "subject,object,t_s";
  for (const auto& n : kGloveColumnNames) csv += "," + std::string(n);
  csv += "\n";
  const auto samples = test::synthetic_hand_samples(1200, 31);
  const auto& sources = glove_joint_sources();
  for (size_t k = 0; k < samples.size(); ++k) {
    std::array<double, kGloveAngles> rad{};
    for (int j = 0; j < kJoints; ++j) {
      const JointSource& src = sources[static_cast<size_t>(j)];
      if (src.column >= 0) rad[static_cast<size_t>(src.column)] = src.sign * samples[k][static_cast<size_t>(j)] * std::numbers::pi / 180.0;
    }
    csv += std::to_string(1 + k % 2) + ",1," + std::to_string(0.01 * static_cast<double>(k));
    for (const double v : rad) csv += "," + std::to_string(v);
    csv += "\n";
  }
  const std::string glove = dir.file("r2g.csv");
  test::write_file(glove, csv);
  const std::string out = dir.file("space.json"), png = dir.file("fig.png"), svg = dir.file("fig.svg");

  std::string stdout_text, stderr_text;
  ASSERT_EQ(test::run_handcap("learn-space --glove '" + glove + "' --out '" + out + "' --dim 6 --plot '" + png +
                                  "' --holdout-subjects wh-s2 --cross-validate --json",
                              &stdout_text, &stderr_text),
            0)
      << stderr_text;
  const ConfigurationSpace s = read_space_json(out);
  EXPECT_EQ(s.dim(), 6);
  EXPECT_EQ(s.basis().size(), 28u);
  const nlohmann::json prov = nlohmann::json::parse(s.provenance());
  EXPECT_EQ(prov["held_out_subjects"], nlohmann::json::array({"wh-s2"}));
  EXPECT_EQ(prov["samples"], 600);
  const nlohmann::json report = nlohmann::json::parse(stdout_text);
  EXPECT_EQ(report["dim"], 6);
  EXPECT_EQ(report["samples"]["total"], 1200);
  EXPECT_EQ(report["holdout"]["report"]["samples"], 600);
  EXPECT_LT(report["holdout"]["report"]["reconstruction_mae_deg"].get<double>(), 3.0);
  EXPECT_EQ(report["cross_validation"]["folds"].size(), 2u);  // leave out each of the two subjects
  EXPECT_EQ(report["variance_by_components"].size(), 20u);
  EXPECT_EQ(report["combinations"].size(), 32u);
  EXPECT_GT(std::filesystem::file_size(png), 1000u);
  EXPECT_NE(stderr_text.find("variance kept by 1..10 components"), std::string::npos);

  ASSERT_EQ(test::run_handcap("learn-space --glove '" + glove + "' --out '" + out + "' --plot '" + svg + "'"), 0);
  EXPECT_NE(test::read_file(svg).find("<svg"), std::string::npos);
  // Usage errors: unknown held-out subject, bad neutral mode.
  EXPECT_EQ(test::run_handcap("learn-space --glove '" + glove + "' --out '" + out + "' --holdout-subjects wh-s9", nullptr,
                              &stderr_text),
            2);
  EXPECT_NE(stderr_text.find("wh-s9"), std::string::npos) << stderr_text;
  EXPECT_EQ(test::run_handcap("learn-space --glove '" + glove + "' --out '" + out + "' --neutral sometimes"), 2);
  EXPECT_EQ(test::run_handcap("learn-space --glove '" + glove + "' --out '" + out + "' --plot fig.jpg"), 2);
  // A malformed glove file: exit code 3 and the file named.
  test::write_file(dir.file("bad.csv"), "subject,T_Rot\n1,0\n");
  EXPECT_EQ(test::run_handcap("learn-space --glove '" + dir.file("bad.csv") + "' --out '" + out + "'", nullptr, &stderr_text), 3);
  EXPECT_NE(stderr_text.find("bad.csv: line 1"), std::string::npos) << stderr_text;
}
