// Pose of a rigid plane (the palm) under scaled orthographic projection from
// point correspondences: paper section 3.1 and its Appendix (eqs. 9-14).
//
// Model points x_i lie in the palm plane z = 0 of the hand frame (mm); image
// points m_i are pixels (docs/formats.md section 1). With A the upper-left 2x2
// block of R the camera gives  m_i = s A x_i + (tx, ty),  the paper's
// t3 m_i = A x_i + t  with s = 1 / t3 and (tx, ty) = t / t3. Centring both point
// sets on their weighted centroids leaves  m^_i = B x^_i  with B = s A; B comes
// from the factorization method, then R and s from B (Appendix). Every B with a
// non-zero singular value is the image of exactly two proper rotations, the
// tilt ambiguity (R31, R32) vs (-R31, -R32): both are returned and the caller
// picks one (continuity, or off-plane extra points: engine/pose/pose_refine.hpp).
//
// Hot path: no allocation, no exceptions; problems are reported as PoseStatus
// and outputs are never NaN. The math and its degenerate cases: docs/pose.md.
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

#include <Eigen/Core>

#include "engine/model/pose.hpp"

namespace handcap {

enum class PoseStatus : uint8_t {
  kOk = 0,
  kTooFewPoints,   // fewer than 3 correspondences with weight > 0
  kCollinear,      // the weighted model points do not span the plane
  kNonFinite,      // NaN or Inf in a point or weight that takes part
  kDegenerate,     // B admits no (R, s): all image points coincide, or no valid root of (14)
  kTooFewMatches,  // ICP: fewer contour points matched an edge than required
  kBadInput,       // inputs inconsistent with configure (image size, too many extra points)
  kNotConfigured,  // configure() was not called
};

std::string_view to_string(PoseStatus status) noexcept;

// How B is obtained from the measurement matrix W (paper 3.1, Tomasi-Kanade [11]).
//
// W stacks the reference frame (the known model points: M^1 = I) over the
// current frame (M^2 = B). Factoring W = M S with the shape S known gives
// M = W S^T (S S^T)^-1: the reference block is exactly I and the current block
// is the weighted least-squares B = (sum w m^ x^T)(sum w x^ x^T)^-1. The
// Tomasi-Kanade rank-2 SVD, which also re-estimates S, yields the same B for
// consistent measurements and a total-least-squares B under noise (it lets the
// model points absorb part of the error); both are offered, the first is the
// default.
enum class Factorization : uint8_t {
  kKnownShape,  // S = the model: weighted least squares (default)
  kRank2Svd,    // rank-2 SVD of W, then D fixed by M^1 = I
};

// Result of the factorization step.
struct AffineFit {
  Eigen::Matrix2d B = Eigen::Matrix2d::Zero();           // m^ = B x^  (px per mm)
  Eigen::Vector2d model_centroid = Eigen::Vector2d::Zero();  // x_bar, weighted (mm)
  Eigen::Vector2d image_centroid = Eigen::Vector2d::Zero();  // m_bar, weighted (px)
  double weight_sum = 0.0;
  int used_points = 0;  // correspondences with weight > 0
};

// Weighted centroids and B. `weights` may be null (all 1); a correspondence
// with weight <= 0 takes no part (its coordinates are not even read, so callers
// may leave garbage there). No allocation.
PoseStatus fit_planar_affine(const Eigen::Vector2d* model, const Eigen::Vector2d* image, const double* weights,
                             int n, Factorization method, AffineFit& out) noexcept;

// Eq. (14) as the quadratic  a q^2 + b q + c = 0  in q = R31^2:
//   a = b1^2 b2^2 - d^2,  b = 2 d^2 - b1^2 b2^2 + b1^4,  c = -d^2.
// Returns the number of real roots (0, 1 or 2) in `roots`, ascending, computed
// without cancellation. For the caller's information: a = det(B)^2 >= 0 and
// c <= 0, so at most one root is positive (the other is <= 0, the paper's
// "usually only two" of four R31 solutions).
int solve_appendix_quadratic(double b1_sq, double b2_sq, double d, std::array<double, 2>& roots) noexcept;

// The two proper rotations and the scale that project the palm plane with B.
struct RotationCandidates {
  std::array<Eigen::Matrix3d, 2> R{Eigen::Matrix3d::Identity(), Eigen::Matrix3d::Identity()};
  double s = 0.0;  // px per mm, = 1 / t3
  // [0] has (R31, R32) with the larger of the two (in magnitude) >= 0, [1] is
  // its mirror (-R31, -R32). Equal when the palm is parallel to the image plane.
};

// Appendix: t3 and the third row of R from B (eqs. 9-14), third column as
// c1 x c2 (the reflections c3 = -c1 x c2 are rejected, det = -1). No allocation.
PoseStatus rotations_from_B(const Eigen::Matrix2d& B, RotationCandidates& out) noexcept;

// Point-to-line variant of the fit (used by the palm ICP, palm_icp.hpp): the
// affine map (B, t) minimising  sum_i w_i (n_i . (B x_i + t - q_i))^2,  the
// distance of each projected model point to the line through its image match
// q_i with unit image normal n_i. Linear in (B, t): 6x6 normal equations
// with a Tikhonov term  damping * sum_k H_kk (theta_k - theta0_k)^2  toward the
// anchor (B0, t0): directions the lines do not constrain (a straight outline
// can slide along itself) keep the anchor's value instead of being singular,
// while constrained directions move off it by a fraction ~damping.
// `out` is filled so that (tx, ty) = image_centroid - B model_centroid holds as
// for fit_planar_affine(). No allocation.
PoseStatus fit_planar_affine_point_to_line(const Eigen::Vector2d* model, const Eigen::Vector2d* normals,
                                           const Eigen::Vector2d* targets, const double* weights, int n,
                                           const Eigen::Matrix2d& B0, const Eigen::Vector2d& t0, double damping,
                                           AffineFit& out) noexcept;

// How well matches constrain the affine map under the point-to-line
// objective: the smallest eigenvalue of its normal matrix with B expressed as
// the displacement (px) it causes at the model points' RMS radius, divided by
// the weight sum. Near 0 when the usable outline degenerates to one or two
// straight lines (e.g. fingers and thumb hide two sides of the palm), where
// the map can stretch along them freely; typical values: docs/pose.md,
// Figures. 0 on invalid input. No allocation.
double point_to_line_observability(const Eigen::Vector2d* model, const Eigen::Vector2d* normals,
                                   const double* weights, int n) noexcept;

// The same objective restricted to B = S B0 with S an image similarity
// (scale, in-plane turn; translation free): 4 unknowns, the tilt of B0 kept.
// The palm ICP's coarse stage: fewer degrees of freedom are far less easily
// pulled onto finger edges next to the palm outline than the full affine map.
// Anchored at (B0, t0) like fit_planar_affine_point_to_line(); B = S B0.
PoseStatus fit_planar_similarity_point_to_line(const Eigen::Vector2d* model, const Eigen::Vector2d* normals,
                                               const Eigen::Vector2d* targets, const double* weights, int n,
                                               const Eigen::Matrix2d& B0, const Eigen::Vector2d& t0,
                                               double damping, AffineFit& out) noexcept;

// Both candidate poses of the plane.
struct PlanarPoseSolution {
  std::array<Pose, 2> candidates{};  // same order as RotationCandidates
  AffineFit fit;
};

// Factorization + Appendix + translation (t1, t2) = t3 m_bar - A x_bar, i.e.
// (tx, ty) = m_bar - B x_bar. On failure `out` holds two default poses.
PoseStatus solve_planar_pose(const Eigen::Vector2d* model, const Eigen::Vector2d* image, const double* weights,
                             int n, PlanarPoseSolution& out,
                             Factorization method = Factorization::kKnownShape) noexcept;

// Appendix + translation for a fit: both candidate poses.
PoseStatus planar_pose_from_fit(const AffineFit& fit, PlanarPoseSolution& out) noexcept;

// The other tilt branch of a rotation (the Appendix's two solutions): (R31,
// R32) and (R13, R23) negated, i.e. the palm normal reflected in the image
// plane. The palm plane projects exactly as before (same upper-left 2x2).
Eigen::Matrix3d mirrored_tilt(const Eigen::Matrix3d& R) noexcept;

// Index (0 or 1) of the candidate whose rotation is closest to `reference`
// (largest trace(reference^T R), i.e. smallest rotation angle between them).
int closest_candidate(const std::array<Pose, 2>& candidates, const Eigen::Matrix3d& reference) noexcept;

}  // namespace handcap
