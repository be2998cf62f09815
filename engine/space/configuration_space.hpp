// The configuration space Xi of the paper (section 2, eq. 1): the 20 joint
// angles reduced by PCA to a low-dimensional space, 28 basis configurations
// b_i (each finger fully extended or fully curled) and the linear manifolds
// L_ij between them. The tracker (section 4.1) projects its estimate onto the
// nearest L_ij, draws s along it (eqs. 4-5) and walks randomly around it (eq. 6).
//
// Learned offline by `handcap learn-space` (engine/space/space_learning.hpp)
// from CyberGlove recordings and shipped as engine/data/space.json
// ("handcap-space/1", docs/configuration-space.md). The hot-path methods
// (from_joints, to_joints, on_manifold, nearest_manifold) use fixed-max-size
// Eigen types only and never allocate.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "engine/model/hand_model.hpp"

namespace handcap::space {

inline constexpr int kMaxDim = 12;
// A point of the configuration space; size dim() at run time, storage on the stack.
using ConfigVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxDim, 1>;
// The 20 joint angles (degrees, order of kJointColumns) as an Eigen vector.
using JointVector = Eigen::Matrix<double, kJoints, 1>;
// Principal axes as columns: 20 x dim, orthonormal.
using AxesMatrix = Eigen::Matrix<double, kJoints, Eigen::Dynamic, 0, kJoints, kMaxDim>;

inline constexpr int kBasisCombinations = 1 << kFingers;  // 32: each finger extended or curled

struct BasisState {
  std::string name;
  uint8_t curled_mask = 0;  // bit f = finger f (kThumb..kLittle) fully curled
  ConfigVector x;           // the state in the space: from_joints(joints)
  JointAngles joints{};     // the posture it stands for (right hand, degrees)
};

struct ManifoldPoint {
  int manifold = -1;  // index into manifolds(); -1 when the space has none
  int i = -1, j = -1;  // its basis states
  double s = 0;       // line parameter: point = s b_i + (1 - s) b_j, s in [0, 1]
  ConfigVector point;  // the projection onto the segment
  double distance = 0;  // ||x - point|| (space units: degrees, Euclidean over the joints)
};

// Everything a space.json holds; the constructor of ConfigurationSpace checks it.
struct SpaceDefinition {
  JointVector mean = JointVector::Zero();
  AxesMatrix axes;            // 20 x dim
  ConfigVector variances;     // deg^2 of the data along each axis
  double variance_kept = 0;   // fraction of the data's total variance kept by the dim axes
  std::vector<double> variance_by_components;  // cumulative fraction kept by 1..20 axes (may be empty)
  double dip_pip_ratio = 0;   // anatomical constraint applied before PCA: DIP = ratio * PIP
  std::vector<BasisState> basis;
  std::vector<std::pair<int, int>> manifolds;  // (i, j) into basis; empty: every pair i < j
  std::string provenance = "{}";               // JSON object: sources, counts, date, command
};

// The first inconsistency of a definition, as a field path and a reason
// ("basis[3].x", "does not match the projection of its joints"); empty path
// and reason when it is valid.
struct DefinitionProblem {
  std::string field;
  std::string reason;
  explicit operator bool() const { return !reason.empty(); }
};
DefinitionProblem check_definition(const SpaceDefinition& definition);

class ConfigurationSpace {
 public:
  // Checks the definition (throws std::invalid_argument naming the field) and
  // precomputes the manifold segments. Start-up only.
  explicit ConfigurationSpace(SpaceDefinition definition);

  int dim() const noexcept { return static_cast<int>(def_.axes.cols()); }

  // joints are RIGHT-hand anatomical angles in degrees (the tracker mirrors
  // abduction for left hands). PCA projection x = A^T (theta - mean).
  ConfigVector from_joints(const JointAngles& joints) const noexcept;
  // Reconstruction theta = mean + A x (not clamped to the joint limits).
  JointAngles to_joints(const ConfigVector& x) const noexcept;

  const std::vector<BasisState>& basis() const noexcept { return def_.basis; }
  const std::vector<std::pair<int, int>>& manifolds() const noexcept { return def_.manifolds; }
  // Manifolds that have basis state k as one end (section 4.1: at b_k the
  // tracker picks one of them with equal probability).
  const std::vector<int>& manifolds_from(int basis_index) const noexcept;

  // s b_i + (1 - s) b_j of manifold m (eq. 5); s is not clamped. Precondition:
  // 0 <= manifold < manifolds().size().
  ConfigVector on_manifold(int manifold, double s) const noexcept;
  // The nearest segment L_ij to x, the projection onto it and its parameter s
  // (section 4.1). Precondition: x.size() == dim().
  ManifoldPoint nearest_manifold(const ConfigVector& x) const noexcept;
  // Projection of x onto one segment (same conventions as nearest_manifold).
  ManifoldPoint project_onto(int manifold, const ConfigVector& x) const noexcept;

  const JointVector& mean() const noexcept { return def_.mean; }
  const AxesMatrix& axes() const noexcept { return def_.axes; }
  const ConfigVector& variances() const noexcept { return def_.variances; }
  double variance_kept() const noexcept { return def_.variance_kept; }
  const std::vector<double>& variance_by_components() const noexcept { return def_.variance_by_components; }
  double dip_pip_ratio() const noexcept { return def_.dip_pip_ratio; }
  const std::string& provenance() const noexcept { return def_.provenance; }
  const SpaceDefinition& definition() const noexcept { return def_; }

 private:
  SpaceDefinition def_;
  // Per manifold m: b_i in column m of origins_, b_j - b_i in column m of
  // directions_, 1 / ||b_j - b_i||^2 in inv_length2_[m]. Sized in the constructor.
  Eigen::MatrixXd origins_, directions_;
  std::vector<double> inv_length2_;
  std::vector<std::vector<int>> manifolds_from_;
};

// Reader and writer of space.json ("handcap-space/1"). `source` names the file
// in error messages; throws FormatError ("space.json: basis[2].mask: ...").
ConfigurationSpace parse_space_json(std::string_view text, std::string_view source);
ConfigurationSpace read_space_json(const std::string& path);
std::string space_json_string(const ConfigurationSpace& space);
void write_space_json(const std::string& path, const ConfigurationSpace& space);

// The shipped space (engine/data/space.json), parsed once on first use.
const ConfigurationSpace& default_space();

// Name of a basis combination: five characters in thumb..little order, the
// finger's initial when curled and '-' when extended ("-----" the open hand,
// "TIMRL" the fist, "T-MRL" pointing with the index).
std::string basis_name(uint8_t curled_mask);

}  // namespace handcap::space
