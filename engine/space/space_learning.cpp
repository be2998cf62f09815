#include "engine/space/space_learning.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/Eigenvalues>

namespace handcap::space {

namespace {

double median_in_place(std::vector<double>& v) {
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

double finger_flexion(const JointAngles& j, int finger) {
  return j[joint_index(finger, kFlex1)] + j[joint_index(finger, kFlex2)] + j[joint_index(finger, kFlex3)];
}

}  // namespace

DipPipFit fit_dip_pip_ratio(const std::vector<JointAngles>& samples) {
  DipPipFit fit;
  double sxy_all = 0.0, sxx_all = 0.0;
  std::array<double, 4> sxy{}, sxx{};
  for (const JointAngles& j : samples)
    for (int f = kIndex; f <= kLittle; ++f) {
      const double pip = j[joint_index(f, kFlex2)], dip = j[joint_index(f, kFlex3)];
      sxy[static_cast<size_t>(f - kIndex)] += pip * dip;
      sxx[static_cast<size_t>(f - kIndex)] += pip * pip;
    }
  for (size_t f = 0; f < 4; ++f) {
    fit.per_finger[f] = sxx[f] > 0.0 ? sxy[f] / sxx[f] : 0.0;
    sxy_all += sxy[f];
    sxx_all += sxx[f];
  }
  fit.ratio = sxx_all > 0.0 ? sxy_all / sxx_all : 0.0;
  double sse = 0.0;
  for (const JointAngles& j : samples)
    for (int f = kIndex; f <= kLittle; ++f) {
      const double r = j[joint_index(f, kFlex3)] - fit.ratio * j[joint_index(f, kFlex2)];
      sse += r * r;
    }
  fit.pairs = samples.size() * 4;
  fit.rms_residual_deg = fit.pairs > 0 ? std::sqrt(sse / static_cast<double>(fit.pairs)) : 0.0;
  return fit;
}

JointAngles apply_anatomical_constraints(const JointAngles& joints, double dip_pip_ratio, const HandModel& model) {
  JointAngles out = joints;
  for (int f = kIndex; f <= kLittle; ++f) {
    const JointLimit& lim = model.fingers[static_cast<size_t>(f)].limits[kFlex3];
    out[joint_index(f, kFlex3)] = std::clamp(dip_pip_ratio * out[joint_index(f, kFlex2)], lim.lo, lim.hi);
  }
  out[joint_index(kMiddle, kAbd)] = 0.0;
  return out;
}

JointVector sample_mean(const std::vector<JointAngles>& samples) {
  JointVector m = JointVector::Zero();
  for (const JointAngles& j : samples) m += Eigen::Map<const JointVector>(j.data());
  return samples.empty() ? m : JointVector(m / static_cast<double>(samples.size()));
}

JointCovariance sample_covariance(const std::vector<JointAngles>& samples, const JointVector& mean, bool unbiased) {
  JointCovariance c = JointCovariance::Zero();
  for (const JointAngles& j : samples) {
    const JointVector d = Eigen::Map<const JointVector>(j.data()) - mean;
    c.selfadjointView<Eigen::Lower>().rankUpdate(d);
  }
  c = c.selfadjointView<Eigen::Lower>();
  const double n = static_cast<double>(samples.size()) - (unbiased ? 1.0 : 0.0);
  return n > 0.0 ? JointCovariance(c / n) : c;
}

PrincipalComponents principal_components(const JointVector& mean, const JointCovariance& cov) {
  const Eigen::SelfAdjointEigenSolver<JointCovariance> eig(cov);
  if (eig.info() != Eigen::Success) throw std::invalid_argument("PCA: eigen decomposition failed");
  PrincipalComponents pc;
  pc.mean = mean;
  double total = 0.0;
  for (int k = 0; k < kJoints; ++k) {
    // Eigen sorts increasingly; keep decreasing order. Constrained joints
    // (DIP tied to PIP, middle abduction fixed) leave ~0 eigenvalues that
    // rounding can make slightly negative.
    const int src = kJoints - 1 - k;
    pc.variances[k] = std::max(0.0, eig.eigenvalues()[src]);
    JointVector axis = eig.eigenvectors().col(src);
    // A joint the constraints hold fixed (middle abduction) has an exactly
    // zero covariance row; the solver leaves ~1e-25 there. Write exact zeros.
    for (int r = 0; r < kJoints; ++r)
      if (cov(r, r) == 0.0) axis[r] = 0.0;
    axis.normalize();
    Eigen::Index arg = 0;
    axis.cwiseAbs().maxCoeff(&arg);
    if (axis[arg] < 0.0) axis = -axis;  // a fixed sign: the same data give the same file
    pc.axes.col(k) = axis;
    total += pc.variances[k];
  }
  double acc = 0.0;
  for (int k = 0; k < kJoints; ++k) {
    acc += pc.variances[k];
    pc.kept[static_cast<size_t>(k)] = total > 0.0 ? std::min(1.0, acc / total) : 1.0;
  }
  return pc;
}

PrincipalComponents principal_components(const std::vector<JointAngles>& samples) {
  if (samples.size() < 2) throw std::invalid_argument("PCA needs at least 2 samples, got " + std::to_string(samples.size()));
  const JointVector mean = sample_mean(samples);
  return principal_components(mean, sample_covariance(samples, mean, true));
}

FingerStates finger_states(const std::vector<JointAngles>& constrained, double fraction) {
  if (constrained.empty()) throw std::invalid_argument("finger states need samples");
  const size_t n = constrained.size();
  const size_t take = std::clamp<size_t>(static_cast<size_t>(std::lround(fraction * static_cast<double>(n))), 1, n);
  FingerStates states;
  std::vector<std::pair<double, size_t>> order(n);
  std::vector<double> values;
  for (int f = 0; f < kFingers; ++f) {
    for (size_t k = 0; k < n; ++k) order[k] = {finger_flexion(constrained[k], f), k};
    std::sort(order.begin(), order.end());
    for (int slot = 0; slot < kJointsPerFinger; ++slot) {
      const auto joint = static_cast<size_t>(joint_index(f, slot));
      values.clear();
      for (size_t k = 0; k < take; ++k) values.push_back(constrained[order[k].second][joint]);
      states.extended[static_cast<size_t>(f)][static_cast<size_t>(slot)] = median_in_place(values);
      values.clear();
      for (size_t k = n - take; k < n; ++k) values.push_back(constrained[order[k].second][joint]);
      states.curled[static_cast<size_t>(f)][static_cast<size_t>(slot)] = median_in_place(values);
    }
  }
  return states;
}

bool combination_excluded(uint8_t curled_mask) {
  const bool middle = curled_mask & (1u << kMiddle), ring = curled_mask & (1u << kRing),
             little = curled_mask & (1u << kLittle);
  return middle && little && !ring;
}

JointAngles combination_joints(const FingerStates& states, uint8_t curled_mask) {
  JointAngles j{};
  for (int f = 0; f < kFingers; ++f) {
    const auto& src = (curled_mask & (1u << f)) ? states.curled[static_cast<size_t>(f)] : states.extended[static_cast<size_t>(f)];
    for (int slot = 0; slot < kJointsPerFinger; ++slot) j[joint_index(f, slot)] = src[static_cast<size_t>(slot)];
  }
  return j;
}

std::array<double, kFingers> curl_fractions(const JointAngles& constrained, const FingerStates& states) {
  std::array<double, kFingers> t{};
  for (int f = 0; f < kFingers; ++f) {
    double num = 0.0, den = 0.0;
    for (int slot = 0; slot < kJointsPerFinger; ++slot) {
      const double e = states.extended[static_cast<size_t>(f)][static_cast<size_t>(slot)];
      const double d = states.curled[static_cast<size_t>(f)][static_cast<size_t>(slot)] - e;
      num += (constrained[joint_index(f, slot)] - e) * d;
      den += d * d;
    }
    t[static_cast<size_t>(f)] = den > 0.0 ? std::clamp(num / den, 0.0, 1.0) : 0.0;
  }
  return t;
}

LearnedSpace learn_space(const std::vector<JointAngles>& samples, const LearnOptions& options, const HandModel& model,
                         const std::string& provenance) {
  if (samples.size() < static_cast<size_t>(2 * kJoints))
    throw std::invalid_argument("too few samples to learn a space (" + std::to_string(samples.size()) + ")");
  LearnReport report;
  report.samples = samples.size();
  report.dip_pip = fit_dip_pip_ratio(samples);
  report.dip_pip_ratio = options.dip_pip_ratio >= 0.0 ? options.dip_pip_ratio : report.dip_pip.ratio;

  std::vector<JointAngles> constrained(samples.size());
  for (size_t k = 0; k < samples.size(); ++k)
    constrained[k] = apply_anatomical_constraints(samples[k], report.dip_pip_ratio, model);

  // Basis postures first: they join the PCA.
  report.states = finger_states(constrained, options.extreme_fraction);
  std::vector<JointAngles> basis_postures;
  for (int mask = 0; mask < kBasisCombinations; ++mask)
    if (!combination_excluded(static_cast<uint8_t>(mask)))
      basis_postures.push_back(combination_joints(report.states, static_cast<uint8_t>(mask)));

  if (!(options.basis_weight >= 0.0 && options.basis_weight < 1.0))
    throw std::invalid_argument("basis_weight must be in [0, 1)");
  const JointVector mean = sample_mean(constrained);
  const JointCovariance data_cov = sample_covariance(constrained, mean, true);
  report.data_pca = principal_components(mean, data_cov);
  if (options.basis_weight > 0.0) {
    // (1 - w) of the weight on the samples, w shared by the basis postures,
    // all about the samples' mean (the space's origin stays the average posture).
    const JointCovariance mixed =
        (1.0 - options.basis_weight) * data_cov + options.basis_weight * sample_covariance(basis_postures, mean, false);
    report.pca = principal_components(mean, mixed);
  } else {
    report.pca = report.data_pca;
  }
  const double data_total = data_cov.trace();
  double acc = 0.0;
  JointVector data_variance_along = JointVector::Zero();
  for (int k = 0; k < kJoints; ++k) {
    data_variance_along[k] = report.pca.axes.col(k).dot(data_cov * report.pca.axes.col(k));
    acc += data_variance_along[k];
    report.data_kept_by_axes[static_cast<size_t>(k)] = data_total > 0.0 ? std::min(1.0, acc / data_total) : 1.0;
  }

  int dim = options.dim;
  if (dim <= 0) {
    dim = kMaxDim;
    for (int k = 0; k < kMaxDim; ++k)
      if (report.data_kept_by_axes[static_cast<size_t>(k)] >= options.variance_target) {
        dim = k + 1;
        break;
      }
  }
  if (dim < 1 || dim > kMaxDim) throw std::invalid_argument("dim must be 1 to " + std::to_string(kMaxDim));
  report.dim = dim;

  SpaceDefinition def;
  def.mean = mean;
  def.axes = report.pca.axes.leftCols(dim);
  // Variances and fractions are the samples' (natural motion), along the axes used.
  def.variances = data_variance_along.head(dim);
  def.variance_kept = report.data_kept_by_axes[static_cast<size_t>(dim - 1)];
  def.variance_by_components.assign(report.data_kept_by_axes.begin(), report.data_kept_by_axes.end());
  def.dip_pip_ratio = report.dip_pip_ratio;
  def.provenance = provenance;

  for (const JointAngles& j : constrained) {
    const auto t = curl_fractions(j, report.states);
    uint8_t nearest = 0;
    bool close = true;
    for (int f = 0; f < kFingers; ++f) {
      const bool curled = t[static_cast<size_t>(f)] >= 0.5;
      nearest |= static_cast<uint8_t>(curled ? 1u << f : 0u);
      close = close && std::abs(t[static_cast<size_t>(f)] - (curled ? 1.0 : 0.0)) <= 0.25;
    }
    ++report.nearest_combination[nearest];
    if (close) ++report.close_to_combination[nearest];
  }

  for (int mask = 0; mask < kBasisCombinations; ++mask) {
    if (combination_excluded(static_cast<uint8_t>(mask))) continue;
    BasisState b;
    b.curled_mask = static_cast<uint8_t>(mask);
    b.name = basis_name(b.curled_mask);
    b.joints = combination_joints(report.states, b.curled_mask);  // == basis_postures[k]
    const Eigen::Map<const JointVector> theta(b.joints.data());
    b.x = def.axes.transpose() * (theta - def.mean);
    def.basis.push_back(std::move(b));
  }
  return {ConfigurationSpace(std::move(def)), report};
}

HoldoutReport evaluate_space(const ConfigurationSpace& space, const std::vector<JointAngles>& samples,
                             const HandModel& model) {
  HoldoutReport r;
  r.samples = samples.size();
  if (samples.empty()) return r;
  std::vector<double> distances;
  distances.reserve(samples.size());
  double recon = 0.0, recon_raw = 0.0, manifold_joint = 0.0, basis_distance = 0.0;
  for (const JointAngles& raw : samples) {
    const JointAngles c = apply_anatomical_constraints(raw, space.dip_pip_ratio(), model);
    const ConfigVector x = space.from_joints(c);
    const JointAngles back = space.to_joints(x);
    const ManifoldPoint p = space.nearest_manifold(x);
    const JointAngles on = space.to_joints(p.point);
    for (size_t j = 0; j < static_cast<size_t>(kJoints); ++j) {
      const double e = std::abs(back[j] - c[j]);
      recon += e;
      r.reconstruction_mae_per_joint[j] += e;
      recon_raw += std::abs(back[j] - raw[j]);
      manifold_joint += std::abs(on[j] - c[j]);
      r.manifold_joint_mae_per_joint[j] += std::abs(on[j] - c[j]);
    }
    distances.push_back(p.distance);
    double nearest_basis = std::numeric_limits<double>::infinity();
    for (const BasisState& b : space.basis()) nearest_basis = std::min(nearest_basis, (x - b.x).norm());
    basis_distance += nearest_basis;
  }
  const double n = static_cast<double>(samples.size());
  r.reconstruction_mae = recon / (n * kJoints);
  r.reconstruction_mae_unconstrained = recon_raw / (n * kJoints);
  for (double& e : r.reconstruction_mae_per_joint) e /= n;
  for (double& e : r.manifold_joint_mae_per_joint) e /= n;
  r.manifold_joint_mae = manifold_joint / (n * kJoints);
  r.basis_distance_mean = basis_distance / n;
  double sum = 0.0;
  for (const double d : distances) sum += d;
  r.manifold_distance_mean = sum / n;
  r.manifold_distance_per_joint = r.manifold_distance_mean / std::sqrt(static_cast<double>(kJoints));
  std::sort(distances.begin(), distances.end());
  r.manifold_distance_median = distances[distances.size() / 2];
  r.manifold_distance_p90 = distances[std::min(distances.size() - 1, static_cast<size_t>(0.9 * n))];
  return r;
}

}  // namespace handcap::space
