#include "engine/pose/planar_pose.hpp"

#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>

namespace handcap {

std::string_view to_string(PoseStatus status) noexcept {
  switch (status) {
    case PoseStatus::kOk: return "ok";
    case PoseStatus::kTooFewPoints: return "too few points";
    case PoseStatus::kCollinear: return "collinear model points";
    case PoseStatus::kNonFinite: return "non-finite input";
    case PoseStatus::kDegenerate: return "degenerate projection";
    case PoseStatus::kTooFewMatches: return "too few edge matches";
    case PoseStatus::kBadInput: return "bad input";
    case PoseStatus::kNotConfigured: return "not configured";
  }
  return "unknown";
}

namespace {

// Relative size of the smaller eigenvalue of the model scatter below which the
// model points count as collinear: a 100 mm palm contour would have to be
// thinner than ~1e-4 mm.
constexpr double kCollinearRatio = 1e-12;

bool finite2(const Eigen::Vector2d& v) { return std::isfinite(v.x()) && std::isfinite(v.y()); }

}  // namespace

PoseStatus fit_planar_affine(const Eigen::Vector2d* model, const Eigen::Vector2d* image, const double* weights,
                             int n, Factorization method, AffineFit& out) noexcept {
  out = AffineFit{};
  if (n <= 0 || model == nullptr || image == nullptr) return PoseStatus::kTooFewPoints;
  // Pass 1: weighted centroids x_bar, m_bar (paper 3.1), input checks.
  double wsum = 0.0;
  Eigen::Vector2d xsum = Eigen::Vector2d::Zero(), msum = Eigen::Vector2d::Zero();
  int used = 0;
  for (int i = 0; i < n; ++i) {
    const double w = weights ? weights[i] : 1.0;
    if (std::isnan(w)) return PoseStatus::kNonFinite;
    if (!(w > 0.0)) continue;
    if (!std::isfinite(w) || !finite2(model[i]) || !finite2(image[i])) return PoseStatus::kNonFinite;
    wsum += w;
    xsum += w * model[i];
    msum += w * image[i];
    ++used;
  }
  out.used_points = used;
  if (used < 3) return PoseStatus::kTooFewPoints;
  const Eigen::Vector2d xbar = xsum / wsum, mbar = msum / wsum;
  if (!finite2(xbar) || !finite2(mbar)) return PoseStatus::kNonFinite;

  // Pass 2: centred second moments. The 4x4 scatter of the weighted
  // measurement matrix W = [x^; m^] diag(sqrt w) is  W W^T = [Sxx Sxm; Smx Smm].
  Eigen::Matrix2d Sxx = Eigen::Matrix2d::Zero(), Smx = Eigen::Matrix2d::Zero(), Smm = Eigen::Matrix2d::Zero();
  for (int i = 0; i < n; ++i) {
    const double w = weights ? weights[i] : 1.0;
    if (!(w > 0.0)) continue;
    const Eigen::Vector2d xh = model[i] - xbar, mh = image[i] - mbar;
    Sxx.noalias() += w * xh * xh.transpose();
    Smx.noalias() += w * mh * xh.transpose();
    Smm.noalias() += w * mh * mh.transpose();
  }
  // Collinear model points: Sxx (nearly) singular.
  const double tr = Sxx.trace();
  const double det = Sxx.determinant();
  // Smallest eigenvalue of a symmetric 2x2, without cancellation issues that matter here.
  const double disc = std::sqrt(std::max(0.0, 0.25 * tr * tr - det));
  const double lmax = 0.5 * tr + disc;
  const double lmin = lmax > 0.0 ? det / lmax : 0.0;
  if (!(lmax > 0.0) || !(lmin > kCollinearRatio * lmax)) return PoseStatus::kCollinear;

  Eigen::Matrix2d B;
  if (method == Factorization::kKnownShape) {
    // M = W S^T (S S^T)^-1 with S the model: the image block is Smx Sxx^-1.
    B = Smx * Sxx.inverse();
  } else {
    // Tomasi-Kanade: rank-2 factorization W ~ M^ S^ with M^ = U2 (the two
    // leading left singular vectors, i.e. eigenvectors of W W^T; the singular
    // values cancel below). M = M^ D with D fixed by the reference block being
    // the model itself, M^1 D = I: D = (M^1)^-1 and B = M^2 (M^1)^-1.
    Eigen::Matrix4d C;
    C << Sxx, Smx.transpose(), Smx, Smm;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(C);
    if (eig.info() != Eigen::Success) return PoseStatus::kDegenerate;
    const Eigen::Matrix<double, 4, 2> U2 = eig.eigenvectors().rightCols<2>();  // ascending eigenvalues
    const Eigen::Matrix2d M1 = U2.topRows<2>(), M2 = U2.bottomRows<2>();
    const double d1 = M1.determinant();
    if (!(std::abs(d1) > 1e-12)) return PoseStatus::kDegenerate;
    B = M2 * M1.inverse();
  }
  if (!B.allFinite()) return PoseStatus::kDegenerate;
  out.B = B;
  out.model_centroid = xbar;
  out.image_centroid = mbar;
  out.weight_sum = wsum;
  return PoseStatus::kOk;
}

int solve_appendix_quadratic(double b1_sq, double b2_sq, double d, std::array<double, 2>& roots) noexcept {
  roots = {0.0, 0.0};
  const double a = b1_sq * b2_sq - d * d;
  const double b = 2.0 * d * d - b1_sq * b2_sq + b1_sq * b1_sq;
  const double c = -d * d;
  if (!std::isfinite(a) || !std::isfinite(b) || !std::isfinite(c)) return 0;
  if (a == 0.0) {  // linear
    if (b == 0.0) return 0;
    roots[0] = -c / b;
    return 1;
  }
  const double disc = b * b - 4.0 * a * c;
  if (disc < 0.0) return 0;
  // Citardauq pairing: q1 = (-b - sign(b) sqrt(disc)) / 2a, q2 = c / (a q1).
  const double sq = std::sqrt(disc);
  const double t = -0.5 * (b + std::copysign(sq, b));
  double r1 = t / a;
  double r2 = t != 0.0 ? c / t : 0.0;
  if (r1 > r2) std::swap(r1, r2);
  roots = {r1, r2};
  return 2;
}

PoseStatus rotations_from_B(const Eigen::Matrix2d& B, RotationCandidates& out) noexcept {
  out = RotationCandidates{};
  if (!B.allFinite()) return PoseStatus::kNonFinite;
  // Work with the column of larger norm as the paper's column 1 ("primary"):
  // then the linear coefficient of (14) is b = b1^2 (b1^2 - b2^2) + 2 d^2 >= 0
  // and the positive root follows without cancellation; (12) divides by the
  // larger b1^2. The other column plays the role of column 2 (eq. 10).
  const double n0 = B.col(0).squaredNorm(), n1 = B.col(1).squaredNorm();
  const int ip = n0 >= n1 ? 0 : 1;
  const int iq = 1 - ip;
  const double b1_sq = ip == 0 ? n0 : n1;
  const double b2_sq = ip == 0 ? n1 : n0;
  const double d = B.col(0).dot(B.col(1));                      // eq. (11)
  if (!(b1_sq > std::numeric_limits<double>::min())) return PoseStatus::kDegenerate;  // B = 0
  const double detB = B.determinant();
  // Eq. (14): a q^2 + b q + c = 0, q = R31^2, with a = b1^2 b2^2 - d^2 written
  // as det(B)^2 (the same quantity, computed without cancellation) and c = -d^2.
  const double a = detB * detB;
  const double b = b1_sq * (b1_sq - b2_sq) + 2.0 * d * d;
  // Since a >= 0 and c <= 0 the roots have opposite signs (or one is 0): the
  // non-negative one is  q = 2 d^2 / (b + sqrt(b^2 + 4 a d^2))  (the other,
  // <= 0, gives an imaginary R31 and is dropped). Write S = b + sqrt(...).
  const double S = b + std::sqrt(b * b + 4.0 * a * d * d);
  double q = 0.0;     // R31^2 of the primary column
  double r31 = 0.0;   // |R31|
  double r32 = 0.0;   // R32 for R31 >= 0
  // (12): t3^2 = (1 - R31^2) / b1^2.
  double t3_sq = 0.0;
  if (S > 0.0) {
    q = 2.0 * d * d / S;
    if (!(q < 1.0)) return PoseStatus::kDegenerate;  // t3 = 0: no valid root
    t3_sq = (1.0 - q) / b1_sq;
    r31 = std::abs(d) * std::sqrt(2.0 / S);
    // (13) is R32 = (d / b1^2)(R31 - 1/R31) = -t3^2 d / R31 (that is (11)); with
    // R31 = |d| sqrt(2/S) it becomes  R32 = -sign(d) t3^2 sqrt(S/2),  which has
    // no division by R31 and stays exact as R31 -> 0 (d -> 0), where its limit
    // is the magnitude given by (10): sqrt(1 - t3^2 b2^2).
    r32 = -std::copysign(1.0, d) * t3_sq * std::sqrt(0.5 * S);
  } else {
    // b = 0 and d = 0: b1 = b2 and the columns are orthogonal, a similarity:
    // the palm is parallel to the image plane, R31 = R32 = 0, t3 = 1 / b1.
    t3_sq = 1.0 / b1_sq;
  }
  if (!(t3_sq > 0.0) || !std::isfinite(t3_sq)) return PoseStatus::kDegenerate;
  const double t3 = std::sqrt(t3_sq);

  // Columns of R: c_k = (t3 B_1k, t3 B_2k, R3k). They are unit and orthogonal
  // by (9)-(11) up to rounding; one symmetric Gram-Schmidt step removes that.
  Eigen::Vector3d cp(t3 * B(0, ip), t3 * B(1, ip), r31);
  Eigen::Vector3d cq(t3 * B(0, iq), t3 * B(1, iq), r32);
  const double e = cp.dot(cq);
  const Eigen::Vector3d cp2 = cp - 0.5 * e * cq, cq2 = cq - 0.5 * e * cp;
  cp = cp2.normalized();
  cq = cq2.normalized();
  const Eigen::Vector3d c0 = ip == 0 ? cp : cq, c1 = ip == 0 ? cq : cp;
  // Completion: c3 = +-(c1 x c2). The minus sign gives det R = -1, a reflection,
  // which the paper rejects; with the tilt sign flip (R31, R32) -> (-R31, -R32)
  // that leaves two proper rotations with identical images of the plane.
  Eigen::Matrix3d R;
  R.col(0) = c0;
  R.col(1) = c1;
  R.col(2) = c0.cross(c1);
  Eigen::Matrix3d Rm = R;
  Rm(2, 0) = -Rm(2, 0);
  Rm(2, 1) = -Rm(2, 1);
  Rm.col(2) = Rm.col(0).cross(Rm.col(1));
  if (!R.allFinite() || !Rm.allFinite()) return PoseStatus::kDegenerate;
  // Order: [0] has the larger-magnitude entry of (R31, R32) >= 0.
  const double lead = std::abs(R(2, 0)) >= std::abs(R(2, 1)) ? R(2, 0) : R(2, 1);
  out.R[0] = lead >= 0.0 ? R : Rm;
  out.R[1] = lead >= 0.0 ? Rm : R;
  out.s = 1.0 / t3;
  return PoseStatus::kOk;
}

PoseStatus fit_planar_affine_point_to_line(const Eigen::Vector2d* model, const Eigen::Vector2d* normals,
                                           const Eigen::Vector2d* targets, const double* weights, int n,
                                           const Eigen::Matrix2d& B0, const Eigen::Vector2d& t0, double damping,
                                           AffineFit& out) noexcept {
  using Vector6d = Eigen::Matrix<double, 6, 1>;
  using Matrix6d = Eigen::Matrix<double, 6, 6>;
  out = AffineFit{};
  if (n <= 0 || model == nullptr || normals == nullptr || targets == nullptr) return PoseStatus::kTooFewPoints;
  if (!B0.allFinite() || !t0.allFinite() || !(damping >= 0.0)) return PoseStatus::kNonFinite;
  double wsum = 0.0;
  Eigen::Vector2d xsum = Eigen::Vector2d::Zero();
  int used = 0;
  for (int i = 0; i < n; ++i) {
    const double w = weights ? weights[i] : 1.0;
    if (std::isnan(w)) return PoseStatus::kNonFinite;
    if (!(w > 0.0)) continue;
    if (!std::isfinite(w) || !finite2(model[i]) || !finite2(normals[i]) || !finite2(targets[i]))
      return PoseStatus::kNonFinite;
    wsum += w;
    xsum += w * model[i];
    ++used;
  }
  out.used_points = used;
  if (used < 3) return PoseStatus::kTooFewPoints;
  const Eigen::Vector2d xbar = xsum / wsum;
  // Unknowns: theta = (B00, B01, B10, B11, c) with c = B xbar + t the image of
  // the model centroid (centring decouples B from the translation). Residual
  // n . (B (x - xbar) + c - q); the current value theta0 comes from (B0, t0).
  Matrix6d H = Matrix6d::Zero();
  Vector6d g = Vector6d::Zero();
  Eigen::Matrix2d Sxx = Eigen::Matrix2d::Zero();
  for (int i = 0; i < n; ++i) {
    const double w = weights ? weights[i] : 1.0;
    if (!(w > 0.0)) continue;
    const Eigen::Vector2d xh = model[i] - xbar, nn = normals[i];
    Vector6d a;
    a << nn.x() * xh.x(), nn.x() * xh.y(), nn.y() * xh.x(), nn.y() * xh.y(), nn.x(), nn.y();
    H.noalias() += w * a * a.transpose();
    g.noalias() += (w * nn.dot(targets[i])) * a;
    Sxx.noalias() += w * xh * xh.transpose();
  }
  const double tr = Sxx.trace(), det = Sxx.determinant();
  const double disc = std::sqrt(std::max(0.0, 0.25 * tr * tr - det));
  const double lmax = 0.5 * tr + disc;
  const double lmin = lmax > 0.0 ? det / lmax : 0.0;
  if (!(lmax > 0.0) || !(lmin > kCollinearRatio * lmax)) return PoseStatus::kCollinear;
  const Eigen::Vector2d c0 = B0 * xbar + t0;
  Vector6d theta0;
  theta0 << B0(0, 0), B0(0, 1), B0(1, 0), B0(1, 1), c0.x(), c0.y();
  // (H + D)(theta - theta0) = g - H theta0, D = damping * diag(H) + a floor so
  // an unconstrained direction (zero row) stays at the anchor theta0.
  Matrix6d A = H;
  const double floor = 1e-12 * std::max(H.trace(), 1e-300);
  for (int k = 0; k < 6; ++k) A(k, k) += damping * H(k, k) + floor;
  const Vector6d step = A.ldlt().solve(g - H * theta0);
  if (!step.allFinite()) return PoseStatus::kDegenerate;
  const Vector6d theta = theta0 + step;
  out.B << theta(0), theta(1), theta(2), theta(3);
  out.model_centroid = xbar;
  out.image_centroid = Eigen::Vector2d(theta(4), theta(5));
  out.weight_sum = wsum;
  return PoseStatus::kOk;
}

double point_to_line_observability(const Eigen::Vector2d* model, const Eigen::Vector2d* normals,
                                   const double* weights, int n) noexcept {
  using Vector6d = Eigen::Matrix<double, 6, 1>;
  using Matrix6d = Eigen::Matrix<double, 6, 6>;
  if (n <= 0 || model == nullptr || normals == nullptr) return 0.0;
  double wsum = 0.0;
  Eigen::Vector2d xsum = Eigen::Vector2d::Zero();
  for (int i = 0; i < n; ++i) {
    const double w = weights ? weights[i] : 1.0;
    if (!(w > 0.0) || !std::isfinite(w) || !finite2(model[i]) || !finite2(normals[i])) continue;
    wsum += w;
    xsum += w * model[i];
  }
  if (!(wsum > 0.0)) return 0.0;
  const Eigen::Vector2d xbar = xsum / wsum;
  double r2 = 0.0;
  for (int i = 0; i < n; ++i) {
    const double w = weights ? weights[i] : 1.0;
    if (!(w > 0.0) || !std::isfinite(w) || !finite2(model[i]) || !finite2(normals[i])) continue;
    r2 += w * (model[i] - xbar).squaredNorm();
  }
  const double rho = std::sqrt(r2 / wsum);
  if (!(rho > 0.0)) return 0.0;
  Matrix6d H = Matrix6d::Zero();
  for (int i = 0; i < n; ++i) {
    const double w = weights ? weights[i] : 1.0;
    if (!(w > 0.0) || !std::isfinite(w) || !finite2(model[i]) || !finite2(normals[i])) continue;
    const Eigen::Vector2d xh = (model[i] - xbar) / rho, nn = normals[i];
    Vector6d a;
    a << nn.x() * xh.x(), nn.x() * xh.y(), nn.y() * xh.x(), nn.y() * xh.y(), nn.x(), nn.y();
    H.noalias() += w * a * a.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Matrix6d> eig(H, Eigen::EigenvaluesOnly);
  if (eig.info() != Eigen::Success) return 0.0;
  return std::max(0.0, eig.eigenvalues()(0)) / wsum;
}

PoseStatus fit_planar_similarity_point_to_line(const Eigen::Vector2d* model, const Eigen::Vector2d* normals,
                                               const Eigen::Vector2d* targets, const double* weights, int n,
                                               const Eigen::Matrix2d& B0, const Eigen::Vector2d& t0,
                                               double damping, AffineFit& out) noexcept {
  out = AffineFit{};
  if (n <= 0 || model == nullptr || normals == nullptr || targets == nullptr) return PoseStatus::kTooFewPoints;
  if (!B0.allFinite() || !t0.allFinite() || !(damping >= 0.0)) return PoseStatus::kNonFinite;
  double wsum = 0.0;
  Eigen::Vector2d xsum = Eigen::Vector2d::Zero();
  int used = 0;
  for (int i = 0; i < n; ++i) {
    const double w = weights ? weights[i] : 1.0;
    if (std::isnan(w)) return PoseStatus::kNonFinite;
    if (!(w > 0.0)) continue;
    if (!std::isfinite(w) || !finite2(model[i]) || !finite2(normals[i]) || !finite2(targets[i]))
      return PoseStatus::kNonFinite;
    wsum += w;
    xsum += w * model[i];
    ++used;
  }
  out.used_points = used;
  if (used < 3) return PoseStatus::kTooFewPoints;
  const Eigen::Vector2d xbar = xsum / wsum;
  // S = [p -q; q p], y = B0 (x - xbar): residual n . (S y + c - target), linear
  // in (p, q, c).
  Eigen::Matrix4d H = Eigen::Matrix4d::Zero();
  Eigen::Vector4d g = Eigen::Vector4d::Zero();
  for (int i = 0; i < n; ++i) {
    const double w = weights ? weights[i] : 1.0;
    if (!(w > 0.0)) continue;
    const Eigen::Vector2d y = B0 * (model[i] - xbar), nn = normals[i];
    const Eigen::Vector4d a(nn.x() * y.x() + nn.y() * y.y(), nn.y() * y.x() - nn.x() * y.y(), nn.x(), nn.y());
    H.noalias() += w * a * a.transpose();
    g.noalias() += (w * nn.dot(targets[i])) * a;
  }
  // Anchor: S = I, c = B0 xbar + t0; Tikhonov term as in the affine fit.
  const Eigen::Vector2d c0 = B0 * xbar + t0;
  const Eigen::Vector4d theta0(1.0, 0.0, c0.x(), c0.y());
  Eigen::Matrix4d A = H;
  const double floor = 1e-12 * std::max(H.trace(), 1e-300);
  for (int k = 0; k < 4; ++k) A(k, k) += damping * H(k, k) + floor;
  const Eigen::Vector4d theta = theta0 + A.ldlt().solve(g - H * theta0);
  if (!theta.allFinite()) return PoseStatus::kDegenerate;
  Eigen::Matrix2d S;
  S << theta(0), -theta(1), theta(1), theta(0);
  out.B = S * B0;
  out.model_centroid = xbar;
  out.image_centroid = Eigen::Vector2d(theta(2), theta(3));
  out.weight_sum = wsum;
  return PoseStatus::kOk;
}

PoseStatus planar_pose_from_fit(const AffineFit& fit, PlanarPoseSolution& out) noexcept {
  out.candidates = {Pose{}, Pose{}};
  out.fit = fit;
  RotationCandidates rc;
  const PoseStatus st = rotations_from_B(out.fit.B, rc);
  if (st != PoseStatus::kOk) return st;
  // Paper: (t1, t2) = t3 m_bar - A x_bar; divided by t3: (tx, ty) = m_bar - B x_bar.
  const Eigen::Vector2d t = out.fit.image_centroid - out.fit.B * out.fit.model_centroid;
  if (!finite2(t)) return PoseStatus::kDegenerate;
  for (int k = 0; k < 2; ++k) {
    out.candidates[k].R = rc.R[k];
    out.candidates[k].s = rc.s;
    out.candidates[k].tx = t.x();
    out.candidates[k].ty = t.y();
  }
  return PoseStatus::kOk;
}

PoseStatus solve_planar_pose(const Eigen::Vector2d* model, const Eigen::Vector2d* image, const double* weights,
                             int n, PlanarPoseSolution& out, Factorization method) noexcept {
  out = PlanarPoseSolution{};
  AffineFit fit;
  const PoseStatus st = fit_planar_affine(model, image, weights, n, method, fit);
  if (st != PoseStatus::kOk) {
    out.fit = fit;
    return st;
  }
  return planar_pose_from_fit(fit, out);
}

Eigen::Matrix3d mirrored_tilt(const Eigen::Matrix3d& R) noexcept {
  Eigen::Matrix3d m = R;
  m(2, 0) = -m(2, 0);
  m(2, 1) = -m(2, 1);
  m.col(2) = m.col(0).cross(m.col(1));  // a proper rotation again
  return m;
}

int closest_candidate(const std::array<Pose, 2>& candidates, const Eigen::Matrix3d& reference) noexcept {
  // trace(Ref^T R) = 1 + 2 cos(angle): larger is closer.
  const double t0 = (reference.transpose() * candidates[0].R).trace();
  const double t1 = (reference.transpose() * candidates[1].R).trace();
  return t1 > t0 ? 1 : 0;
}

}  // namespace handcap
