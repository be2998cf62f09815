#include "engine/space/configuration_space.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "engine/data/embedded.hpp"
#include "engine/io/format_error.hpp"
#include "engine/io/json_fields.hpp"

namespace handcap::space {

namespace {

constexpr double kMaxAngleDeg = 360.0;
// Axes are unit vectors written with round-trip precision; anything further
// off than this was edited by hand or truncated.
constexpr double kOrthonormalTolerance = 1e-6;
// A basis state's x must be the projection of its joints (degrees).
constexpr double kProjectionTolerance = 1e-6;

std::string index_path(const char* array, size_t i) { return std::string(array) + "[" + std::to_string(i) + "]"; }

std::vector<std::pair<int, int>> all_pairs(int n) {
  std::vector<std::pair<int, int>> pairs;
  pairs.reserve(static_cast<size_t>(n * (n - 1) / 2));
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) pairs.emplace_back(i, j);
  return pairs;
}

ConfigVector project(const SpaceDefinition& d, const JointAngles& joints) {
  const Eigen::Map<const JointVector> theta(joints.data());
  return d.axes.transpose() * (theta - d.mean);
}

}  // namespace

std::string basis_name(uint8_t curled_mask) {
  std::string name(kFingers, '-');
  static constexpr char kInitials[kFingers] = {'T', 'I', 'M', 'R', 'L'};
  for (int f = 0; f < kFingers; ++f)
    if (curled_mask & (1u << f)) name[static_cast<size_t>(f)] = kInitials[f];
  return name;
}

DefinitionProblem check_definition(const SpaceDefinition& d) {
  const auto dim = d.axes.cols();
  if (dim < 1 || dim > kMaxDim) return {"dim", "must be 1 to " + std::to_string(kMaxDim)};
  for (int r = 0; r < kJoints; ++r)
    if (!std::isfinite(d.mean[r]) || std::abs(d.mean[r]) > kMaxAngleDeg)
      return {index_path("mean", static_cast<size_t>(r)), "must be a finite angle"};
  for (Eigen::Index a = 0; a < dim; ++a) {
    if (!d.axes.col(a).allFinite()) return {index_path("axes", static_cast<size_t>(a)), "must be finite"};
    for (Eigen::Index b = 0; b <= a; ++b) {
      const double dot = d.axes.col(a).dot(d.axes.col(b));
      if (std::abs(dot - (a == b ? 1.0 : 0.0)) > kOrthonormalTolerance)
        return {index_path("axes", static_cast<size_t>(a)),
                a == b ? "must be a unit vector" : "must be orthogonal to axes[" + std::to_string(b) + "]"};
    }
  }
  if (d.variances.size() != dim) return {"variances", "must have dim elements"};
  for (Eigen::Index a = 0; a < dim; ++a)
    if (!std::isfinite(d.variances[a]) || d.variances[a] < 0.0)
      return {index_path("variances", static_cast<size_t>(a)), "must be finite and >= 0"};
  if (!(d.variance_kept >= 0.0 && d.variance_kept <= 1.0)) return {"variance_kept", "must be in [0, 1]"};
  if (!d.variance_by_components.empty() && d.variance_by_components.size() != static_cast<size_t>(kJoints))
    return {"variance_by_components", "must have 20 elements"};
  for (size_t k = 0; k < d.variance_by_components.size(); ++k)
    if (!(d.variance_by_components[k] >= 0.0 && d.variance_by_components[k] <= 1.0 + 1e-9))
      return {index_path("variance_by_components", k), "must be in [0, 1]"};
  if (!(d.dip_pip_ratio >= 0.0 && d.dip_pip_ratio <= 2.0)) return {"dip_pip_ratio", "must be in [0, 2]"};

  const size_t n = d.basis.size();
  if (n < 2 || n > static_cast<size_t>(kBasisCombinations))
    return {"basis", "must have 2 to " + std::to_string(kBasisCombinations) + " states"};
  std::set<int> masks;
  for (size_t k = 0; k < n; ++k) {
    const BasisState& b = d.basis[k];
    const std::string path = index_path("basis", k);
    if (b.name.empty()) return {path + ".name", "must not be empty"};
    if (b.curled_mask >= kBasisCombinations) return {path + ".mask", "must be 0 to 31"};
    if (!masks.insert(b.curled_mask).second) return {path + ".mask", "repeats an earlier state's mask"};
    for (int r = 0; r < kJoints; ++r)
      if (!std::isfinite(b.joints[static_cast<size_t>(r)]) || std::abs(b.joints[static_cast<size_t>(r)]) > kMaxAngleDeg)
        return {path + ".joints[" + std::to_string(r) + "]", "must be a finite angle"};
    if (b.x.size() != dim) return {path + ".x", "must have dim elements"};
    if (!b.x.allFinite()) return {path + ".x", "must be finite"};
    if ((b.x - project(d, b.joints)).cwiseAbs().maxCoeff() > kProjectionTolerance)
      return {path + ".x", "does not match the projection of its joints"};
  }
  std::set<std::pair<int, int>> seen;
  for (size_t m = 0; m < d.manifolds.size(); ++m) {
    const auto [i, j] = d.manifolds[m];
    const std::string path = index_path("manifolds", m);
    if (i < 0 || j < 0 || static_cast<size_t>(i) >= n || static_cast<size_t>(j) >= n)
      return {path, "basis index out of range"};
    if (i == j) return {path, "must join two different basis states"};
    if (!seen.insert(std::minmax(i, j)).second) return {path, "repeats an earlier manifold"};
    if ((d.basis[static_cast<size_t>(i)].x - d.basis[static_cast<size_t>(j)].x).squaredNorm() == 0.0)
      return {path, "joins two states at the same point"};
  }
  return {};
}

ConfigurationSpace::ConfigurationSpace(SpaceDefinition definition) : def_(std::move(definition)) {
  if (def_.manifolds.empty()) def_.manifolds = all_pairs(static_cast<int>(def_.basis.size()));
  if (const DefinitionProblem p = check_definition(def_)) throw std::invalid_argument(p.field + ": " + p.reason);
  const int d = dim();
  const auto m_count = static_cast<Eigen::Index>(def_.manifolds.size());
  origins_.resize(d, m_count);
  directions_.resize(d, m_count);
  inv_length2_.resize(def_.manifolds.size());
  manifolds_from_.assign(def_.basis.size(), {});
  for (Eigen::Index m = 0; m < m_count; ++m) {
    const auto [i, j] = def_.manifolds[static_cast<size_t>(m)];
    origins_.col(m) = def_.basis[static_cast<size_t>(i)].x;
    directions_.col(m) = def_.basis[static_cast<size_t>(j)].x - def_.basis[static_cast<size_t>(i)].x;
    inv_length2_[static_cast<size_t>(m)] = 1.0 / directions_.col(m).squaredNorm();
    manifolds_from_[static_cast<size_t>(i)].push_back(static_cast<int>(m));
    manifolds_from_[static_cast<size_t>(j)].push_back(static_cast<int>(m));
  }
}

ConfigVector ConfigurationSpace::from_joints(const JointAngles& joints) const noexcept {
  const Eigen::Map<const JointVector> theta(joints.data());
  return def_.axes.transpose() * (theta - def_.mean);
}

JointAngles ConfigurationSpace::to_joints(const ConfigVector& x) const noexcept {
  assert(x.size() == dim());
  JointAngles out;
  Eigen::Map<JointVector> theta(out.data());
  theta.noalias() = def_.mean + def_.axes * x;
  return out;
}

const std::vector<int>& ConfigurationSpace::manifolds_from(int basis_index) const noexcept {
  static const std::vector<int> kNone;
  if (basis_index < 0 || static_cast<size_t>(basis_index) >= manifolds_from_.size()) return kNone;
  return manifolds_from_[static_cast<size_t>(basis_index)];
}

ConfigVector ConfigurationSpace::on_manifold(int manifold, double s) const noexcept {
  assert(manifold >= 0 && static_cast<size_t>(manifold) < def_.manifolds.size());
  // eq. 5: s b_i + (1 - s) b_j = b_i + (1 - s)(b_j - b_i).
  return origins_.col(manifold) + (1.0 - s) * directions_.col(manifold);
}

ManifoldPoint ConfigurationSpace::project_onto(int manifold, const ConfigVector& x) const noexcept {
  assert(x.size() == dim());
  const auto m = static_cast<Eigen::Index>(manifold);
  const ConfigVector offset = x - origins_.col(m);
  // Section 4.1 prints s = 1 - (X - b_i)^T (b_j - b_i) / ||b_j - b_i||, which
  // misses the square: with ||.||^2 the fraction is the projection's position
  // along b_i -> b_j, so s = 1 at b_i and s = 0 at b_j (matching eq. 5). The
  // projection is clamped to the segment, s to [0, 1].
  const double t = std::clamp(offset.dot(directions_.col(m)) * inv_length2_[static_cast<size_t>(manifold)], 0.0, 1.0);
  ManifoldPoint p;
  p.manifold = manifold;
  p.i = def_.manifolds[static_cast<size_t>(manifold)].first;
  p.j = def_.manifolds[static_cast<size_t>(manifold)].second;
  p.s = 1.0 - t;
  p.point = origins_.col(m) + t * directions_.col(m);
  p.distance = (x - p.point).norm();
  return p;
}

ManifoldPoint ConfigurationSpace::nearest_manifold(const ConfigVector& x) const noexcept {
  assert(x.size() == dim());
  int best = -1;
  double best_d2 = std::numeric_limits<double>::infinity();
  double best_t = 0.0;
  const auto count = static_cast<Eigen::Index>(def_.manifolds.size());
  for (Eigen::Index m = 0; m < count; ++m) {
    const ConfigVector offset = x - origins_.col(m);
    const double t = std::clamp(offset.dot(directions_.col(m)) * inv_length2_[static_cast<size_t>(m)], 0.0, 1.0);
    const double d2 = (offset - t * directions_.col(m)).squaredNorm();
    if (d2 < best_d2) {
      best_d2 = d2;
      best = static_cast<int>(m);
      best_t = t;
    }
  }
  ManifoldPoint p;
  if (best < 0) return p;
  p.manifold = best;
  p.i = def_.manifolds[static_cast<size_t>(best)].first;
  p.j = def_.manifolds[static_cast<size_t>(best)].second;
  p.s = 1.0 - best_t;  // see project_onto for the corrected formula of section 4.1
  p.point = origins_.col(best) + best_t * directions_.col(best);
  p.distance = std::sqrt(best_d2);
  return p;
}

// ---------------------------------------------------------------------------
// space.json

namespace {

constexpr const char* kFormat = "handcap-space/1";

JointAngles joint_array(const json_fields::Reader& rd, const nlohmann::json& v, const std::string& path) {
  const auto& a = rd.array(v, path, kJoints, kJoints);
  JointAngles out{};
  for (size_t r = 0; r < static_cast<size_t>(kJoints); ++r)
    out[r] = rd.number(a[r], json_fields::Reader::index(path, r), -kMaxAngleDeg, kMaxAngleDeg);
  return out;
}

ConfigVector config_array(const json_fields::Reader& rd, const nlohmann::json& v, const std::string& path, int dim,
                          double lo, double hi) {
  const auto& a = rd.array(v, path, static_cast<size_t>(dim), static_cast<size_t>(dim));
  ConfigVector out(dim);
  for (int k = 0; k < dim; ++k) out[k] = rd.number(a[static_cast<size_t>(k)], json_fields::Reader::index(path, static_cast<size_t>(k)), lo, hi);
  return out;
}

}  // namespace

ConfigurationSpace parse_space_json(std::string_view text, std::string_view source) {
  using json_fields::Reader;
  const Reader rd(source);
  const nlohmann::json root = rd.parse(text);
  if (!root.is_object()) rd.fail("", "top level must be a JSON object");
  const std::string format = rd.string(rd.member(root, "", "format"), "format");
  if (format != kFormat) rd.fail("format", std::string("expected \"") + kFormat + "\", got \"" + format + "\"");

  const int dim = static_cast<int>(rd.integer(rd.member(root, "", "dim"), "dim", 1, kMaxDim));
  if (const auto* names = rd.optional_member(root, "", "joints")) {
    const auto& a = rd.array(*names, "joints", kJoints, kJoints);
    for (size_t r = 0; r < static_cast<size_t>(kJoints); ++r)
      if (rd.string(a[r], Reader::index("joints", r)) != kJointColumns[r])
        rd.fail(Reader::index("joints", r), "expected \"" + std::string(kJointColumns[r]) + "\" (formats.md section 3 order)");
  }

  SpaceDefinition d;
  const JointAngles mean = joint_array(rd, rd.member(root, "", "mean"), "mean");
  d.mean = Eigen::Map<const JointVector>(mean.data());
  const auto& axes = rd.array(rd.member(root, "", "axes"), "axes", static_cast<size_t>(dim), static_cast<size_t>(dim));
  d.axes.resize(kJoints, dim);
  for (int a = 0; a < dim; ++a) {
    const std::string path = Reader::index("axes", static_cast<size_t>(a));
    const auto& col = rd.array(axes[static_cast<size_t>(a)], path, kJoints, kJoints);
    for (int r = 0; r < kJoints; ++r) d.axes(r, a) = rd.number(col[static_cast<size_t>(r)], Reader::index(path, static_cast<size_t>(r)), -1.0, 1.0);
  }
  d.variances = config_array(rd, rd.member(root, "", "variances"), "variances", dim, 0.0, 1e6);
  d.variance_kept = rd.number(rd.member(root, "", "variance_kept"), "variance_kept", 0.0, 1.0);
  if (const auto* v = rd.optional_member(root, "", "variance_by_components")) {
    const auto& a = rd.array(*v, "variance_by_components", kJoints, kJoints);
    for (size_t k = 0; k < a.size(); ++k) d.variance_by_components.push_back(rd.number(a[k], Reader::index("variance_by_components", k), 0.0, 1.0));
  }
  d.dip_pip_ratio = rd.number(rd.member(root, "", "dip_pip_ratio"), "dip_pip_ratio", 0.0, 2.0);

  const auto& basis = rd.array(rd.member(root, "", "basis"), "basis", 2, kBasisCombinations);
  for (size_t k = 0; k < basis.size(); ++k) {
    const std::string path = Reader::index("basis", k);
    BasisState b;
    b.name = rd.string(rd.member(basis[k], path, "name"), path + ".name");
    b.curled_mask = static_cast<uint8_t>(rd.integer(rd.member(basis[k], path, "mask"), path + ".mask", 0, kBasisCombinations - 1));
    b.x = config_array(rd, rd.member(basis[k], path, "x"), path + ".x", dim, -1e4, 1e4);
    b.joints = joint_array(rd, rd.member(basis[k], path, "joints"), path + ".joints");
    d.basis.push_back(std::move(b));
  }

  if (const auto* m = rd.optional_member(root, "", "manifolds")) {
    if (m->is_string()) {
      if (m->get<std::string>() != "all-pairs") rd.fail("manifolds", "must be \"all-pairs\" or a list of [i, j] pairs");
    } else {
      const auto& list = rd.array(*m, "manifolds", 1, basis.size() * basis.size());
      const auto n = static_cast<long long>(basis.size());
      for (size_t k = 0; k < list.size(); ++k) {
        const std::string path = Reader::index("manifolds", k);
        const auto& pair = rd.array(list[k], path, 2, 2);
        d.manifolds.emplace_back(static_cast<int>(rd.integer(pair[0], Reader::index(path, 0), 0, n - 1)),
                                 static_cast<int>(rd.integer(pair[1], Reader::index(path, 1), 0, n - 1)));
      }
    }
  }

  if (const auto* p = rd.optional_member(root, "", "provenance")) {
    if (!p->is_object()) rd.fail("provenance", "must be an object");
    d.provenance = p->dump(2);
  }

  if (d.manifolds.empty()) d.manifolds = all_pairs(static_cast<int>(d.basis.size()));
  if (const DefinitionProblem problem = check_definition(d)) rd.fail(problem.field, problem.reason);
  return ConfigurationSpace(std::move(d));
}

ConfigurationSpace read_space_json(const std::string& path) {
  return parse_space_json(read_text_file(path, kMaxJsonBytes), path);
}

std::string space_json_string(const ConfigurationSpace& space) {
  // Written by hand around nlohmann's compact dumps so that every array of
  // numbers stays on one line (a readable, diffable file); numbers keep
  // round-trip precision, so parse(write(x)) == x exactly.
  const SpaceDefinition& d = space.definition();
  auto numbers = [](const double* v, Eigen::Index n) {
    return nlohmann::json(std::vector<double>(v, v + n)).dump();
  };
  std::string out = "{\n";
  auto field = [&out](const char* key, const std::string& value, bool last = false) {
    out.append(" \"").append(key).append("\": ").append(value).append(last ? "\n" : ",\n");
  };
  field("format", nlohmann::json(kFormat).dump());
  field("dim", std::to_string(space.dim()));
  nlohmann::json names = nlohmann::json::array();
  for (const auto& name : kJointColumns) names.push_back(std::string(name));
  field("joints", names.dump());
  field("mean", numbers(d.mean.data(), kJoints));
  std::string axes = "[\n";
  for (int a = 0; a < space.dim(); ++a) {
    const JointVector col = d.axes.col(a);
    axes.append("  ").append(numbers(col.data(), kJoints)).append(a + 1 < space.dim() ? ",\n" : "\n");
  }
  field("axes", axes + " ]");
  field("variances", numbers(d.variances.data(), d.variances.size()));
  field("variance_kept", nlohmann::json(d.variance_kept).dump());
  if (!d.variance_by_components.empty()) field("variance_by_components", nlohmann::json(d.variance_by_components).dump());
  field("dip_pip_ratio", nlohmann::json(d.dip_pip_ratio).dump());
  std::string basis = "[\n";
  for (size_t k = 0; k < d.basis.size(); ++k) {
    const BasisState& b = d.basis[k];
    basis.append("  {\"name\": ").append(nlohmann::json(b.name).dump());
    basis.append(", \"mask\": ").append(std::to_string(b.curled_mask));
    basis.append(",\n   \"x\": ").append(numbers(b.x.data(), b.x.size()));
    basis.append(",\n   \"joints\": ").append(numbers(b.joints.data(), kJoints));
    basis.append(k + 1 < d.basis.size() ? "},\n" : "}\n");
  }
  field("basis", basis + " ]");
  if (d.manifolds == all_pairs(static_cast<int>(d.basis.size()))) {
    field("manifolds", "\"all-pairs\"");
  } else {
    nlohmann::json list = nlohmann::json::array();
    for (const auto& [i, j] : d.manifolds) list.push_back({i, j});
    field("manifolds", list.dump());
  }
  // Provenance keys come out sorted (nlohmann::json), the same after any number of round trips.
  std::string provenance = nlohmann::json::parse(d.provenance).dump(2);
  for (size_t pos = provenance.find('\n'); pos != std::string::npos; pos = provenance.find('\n', pos + 2))
    provenance.insert(pos + 1, " ");
  field("provenance", provenance, true);
  out.append("}\n");
  return out;
}

void write_space_json(const std::string& path, const ConfigurationSpace& space) {
  const std::string text = space_json_string(space);
  std::ofstream out(path, std::ios::binary);
  if (!out) throw OutputError(path + ": cannot open for writing");
  out << text;
  if (!out.flush()) throw OutputError(path + ": write failed");
}

const ConfigurationSpace& default_space() {
  static const ConfigurationSpace space = parse_space_json(embedded::space_json(), "<built-in configuration space>");
  return space;
}

}  // namespace handcap::space
