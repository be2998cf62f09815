// Learning the configuration space from joint-angle samples (paper section 2)
// and measuring how well it describes samples it was not learned from.
//
//   samples (clamped to the joint limits)
//     -> anatomical constraints: DIP = r * PIP (r fitted), middle abduction 0
//     -> per finger "fully extended" / "fully curled" from the data's extremes
//     -> 28 basis states = 32 combinations minus the 4 with the ring finger
//        extended between a curled middle and a curled little finger
//     -> PCA of the constrained 20-D vectors, with the 28 basis postures
//        given a share of the weight (basis_weight) so that the space holds
//        the configurations it is built from, keep `dim` axes
//     -> manifolds L_ij between every pair (eq. 1)
// Why the basis postures join the PCA: grasp recordings rarely move one
// finger alone, so the samples' own principal axes leave out the directions
// of e.g. "only the middle finger curled" (8 axes reconstruct such states
// 50 deg off); the paper's "various hand motions" had them. See
// docs/configuration-space.md, "Dimension".
// Start-up / offline code: allocates freely, throws on bad input.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "engine/model/hand_model.hpp"
#include "engine/space/configuration_space.hpp"

namespace handcap::space {

struct LearnOptions {
  int dim = 0;                     // 0: the fewest axes keeping variance_target
  double variance_target = 0.95;   // used when dim == 0
  double dip_pip_ratio = -1.0;     // < 0: fit on the data
  double extreme_fraction = 0.05;  // per finger, the most extended / curled 5% define its two states
  double basis_weight = 0.2;       // share of the PCA's weight given to the basis postures (0: samples only)
};

// DIP = r * PIP fitted by least squares through the origin over the four
// fingers (the glove's DIP readings against its PIP readings).
struct DipPipFit {
  double ratio = 0.0;
  std::array<double, 4> per_finger{};  // index, middle, ring, little
  double rms_residual_deg = 0.0;       // of DIP about r * PIP
  size_t pairs = 0;
};
DipPipFit fit_dip_pip_ratio(const std::vector<JointAngles>& samples);

// The constraints the paper applies before PCA: DIP = ratio * PIP (within
// the DIP limits) and the middle finger's abduction at 0 (the reference).
JointAngles apply_anatomical_constraints(const JointAngles& joints, double dip_pip_ratio, const HandModel& model);

struct PrincipalComponents {
  JointVector mean = JointVector::Zero();
  Eigen::Matrix<double, kJoints, kJoints> axes;  // columns, by decreasing variance; largest entry positive
  JointVector variances = JointVector::Zero();   // eigenvalues, decreasing, >= 0
  std::array<double, kJoints> kept{};            // cumulative fraction of the variance kept by 1..20 axes
};
using JointCovariance = Eigen::Matrix<double, kJoints, kJoints>;
// Covariance PCA (degrees, not whitened). Throws std::invalid_argument on < 2 samples.
PrincipalComponents principal_components(const std::vector<JointAngles>& samples);
// PCA of a given covariance about a given mean (kept = fractions of its trace).
PrincipalComponents principal_components(const JointVector& mean, const JointCovariance& covariance);
JointVector sample_mean(const std::vector<JointAngles>& samples);
// Covariance about `mean` (divided by n - 1 when mean is the samples' own, n otherwise: pass `unbiased`).
JointCovariance sample_covariance(const std::vector<JointAngles>& samples, const JointVector& mean, bool unbiased);

// Per finger, its joints (flex1, abd, flex2, flex3) fully extended and fully
// curled: the per-joint medians of the `fraction` of samples with the least
// and the most flexion (flex1 + flex2 + flex3) of that finger.
struct FingerStates {
  std::array<std::array<double, kJointsPerFinger>, kFingers> extended{}, curled{};
};
FingerStates finger_states(const std::vector<JointAngles>& constrained, double fraction);

// The combinations left out of the 32: ring extended while middle and little
// are curled (thumb and index either way). The flexors of middle, ring and
// little share one muscle belly (FDP) and their extensors are tied by the
// juncturae tendinum, so the ring cannot stay straight between two fully
// curled neighbours (docs/configuration-space.md).
bool combination_excluded(uint8_t curled_mask);
JointAngles combination_joints(const FingerStates& states, uint8_t curled_mask);

// How far each finger of a sample is from extended (0) to curled (1): its
// projection onto the segment between the two states in its joint space.
std::array<double, kFingers> curl_fractions(const JointAngles& constrained, const FingerStates& states);

struct LearnReport {
  size_t samples = 0;
  DipPipFit dip_pip;             // the fit (also when the ratio was given)
  double dip_pip_ratio = 0.0;    // the ratio used
  PrincipalComponents data_pca;  // PCA of the samples alone (what "variance kept" means for glove data)
  PrincipalComponents pca;       // the axes used: samples and basis postures (== data_pca when basis_weight is 0)
  // Fraction of the SAMPLES' variance kept by the first 1..20 axes of `pca`.
  std::array<double, kJoints> data_kept_by_axes{};
  int dim = 0;
  FingerStates states;
  // Per combination (mask 0..31): samples whose fingers' curl fractions round
  // to it, and samples within 0.25 of it on every finger.
  std::array<size_t, kBasisCombinations> nearest_combination{}, close_to_combination{};
  size_t clamped_values = 0;     // filled by the caller
};

struct LearnedSpace {
  ConfigurationSpace space;
  LearnReport report;
};

// `samples` are clamped joint angles (right hand, degrees). `provenance` is
// the JSON object stored with the space. Throws std::invalid_argument.
LearnedSpace learn_space(const std::vector<JointAngles>& samples, const LearnOptions& options,
                         const HandModel& model, const std::string& provenance);

// How well a space describes samples (typically held out of its learning).
struct HoldoutReport {
  size_t samples = 0;
  // Mean absolute error over samples and the 20 joints, degrees, of the
  // reconstruction to_joints(from_joints(theta)):
  double reconstruction_mae = 0.0;                // against the constrained sample (the PCA's own error)
  double reconstruction_mae_unconstrained = 0.0;  // against the clamped glove sample (adds the DIP/middle constraint)
  std::array<double, kJoints> reconstruction_mae_per_joint{};
  // Distance to the nearest manifold L_ij in the space (degrees, Euclidean
  // over the 20 joints): mean, median, 90th percentile; and per joint.
  double manifold_distance_mean = 0.0, manifold_distance_median = 0.0, manifold_distance_p90 = 0.0;
  double manifold_distance_per_joint = 0.0;  // mean distance / sqrt(20): the angle per joint if spread evenly
  // Mean absolute joint error (degrees) between the constrained sample and
  // the joints of its nearest manifold point: what the manifold prior misses.
  double manifold_joint_mae = 0.0;
  std::array<double, kJoints> manifold_joint_mae_per_joint{};
  // For comparison: distance to the nearest basis state alone.
  double basis_distance_mean = 0.0;
};
HoldoutReport evaluate_space(const ConfigurationSpace& space, const std::vector<JointAngles>& samples,
                             const HandModel& model);

}  // namespace handcap::space
