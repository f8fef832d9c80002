// Quaternions, rotations and frames: the one place where the project's conventions are stated.
//
// Frames
//   W  world frame, fixed, the paper's: x north/forward, y east, z DOWN (gravity is +z, as in NED).
//      A descent is a positive v_z; the paper's Case 1 square puts the followers (z = +1) below
//      the leaders (z = 0).
//   B  body frame of an agent, FRD (forward, right, down), attached to its geometric centre.
//   F  formation (heading) frame of an agent: the body frame with its tilt removed, i.e. the
//      twist of q_WB about W's z axis (heading_of below). Desired bearings g*_ij are constant
//      in F. For a level agent F = B.
//
// Quaternions
//   Hamilton product, stored as Eigen::Quaterniond (x, y, z, w in memory; constructed as
//   Quaterniond(w, x, y, z)). On the wire and in CSV files they are named fields qw qx qy qz.
//   q_WB is the attitude of an agent: it maps body vectors to world vectors, v_W = q_WB * v_B.
//   Eigen's q_WB.toRotationMatrix() is R_WB. The paper's R(Q) of eq. (5) maps world to body,
//   so R(Q) = R_WB^T = paper_R(q_WB).
//   Angular velocity omega_B is the body rate: q_WB' = 1/2 q_WB (x) (omega_B, 0), eq. (6).
//
// Relative attitude (eq. 8): Q_ij = Q_j^-1 (x) Q_i = q_BjBi, taken with the canonical sign
// (w >= 0) so that a control law never unwinds. paper_R(Q_ij) = R(Q_i) R(Q_j)^T maps vectors
// in B_j to B_i.
//
// Units: SI throughout (m, m/s, m/s^2, rad, rad/s, kg, kg m^2, N m, s).
#pragma once

#include <algorithm>
#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace bsw {

inline constexpr double kPi = 3.14159265358979323846;

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Quaterniond;

/// S(x) of the paper: skew(x) * y == x.cross(y).
inline Mat3 skew(const Vec3& x) {
  Mat3 s;
  s << 0.0, -x.z(), x.y(),  //
      x.z(), 0.0, -x.x(),   //
      -x.y(), x.x(), 0.0;
  return s;
}

/// The sign of q with w >= 0 (Q and -Q are the same attitude). Ties at w == 0 keep q.
inline Quat canonical(const Quat& q) {
  return q.w() < 0.0 ? Quat(-q.w(), -q.x(), -q.y(), -q.z()) : q;
}

/// The paper's R(Q), eq. (5): maps world vectors into the body frame of a body-to-world Q.
inline Mat3 paper_R(const Quat& q_WB) { return q_WB.toRotationMatrix().transpose(); }

/// The paper's T(Q) (4x3), rows ordered vector-first (x, y, z, w) as the paper writes Q.
inline Eigen::Matrix<double, 4, 3> paper_T(const Quat& q) {
  Eigen::Matrix<double, 4, 3> t;
  t.topRows<3>() = q.w() * Mat3::Identity() + skew(q.vec());
  t.bottomRows<1>() = -q.vec().transpose();
  return t;
}

/// Time derivative of a body-to-world attitude for body rate omega_B: 1/2 q (x) (omega, 0).
inline Eigen::Vector4d quat_derivative_coeffs(const Quat& q, const Vec3& omega_B) {
  // Returned in Eigen's coefficient order (x, y, z, w); equals 1/2 T(Q) omega, written out.
  const Vec3 v = 0.5 * (q.w() * omega_B + q.vec().cross(omega_B));
  return {v.x(), v.y(), v.z(), -0.5 * q.vec().dot(omega_B)};
}

/// Relative attitude Q_ij = Q_j^-1 (x) Q_i (eq. 8), canonical sign.
inline Quat relative_attitude(const Quat& q_WBi, const Quat& q_WBj) {
  return canonical(q_WBj.conjugate() * q_WBi);
}

/// Yaw (rad) of a body-to-world attitude, ZYX Euler convention: atan2 of the body x axis
/// projected on the world x-y plane.
inline double yaw_of(const Quat& q) {
  return std::atan2(2.0 * (q.w() * q.z() + q.x() * q.y()),
                    1.0 - 2.0 * (q.y() * q.y() + q.z() * q.z()));
}

/// Roll, pitch, yaw (rad), ZYX convention (R_WB = Rz(yaw) Ry(pitch) Rx(roll)), for plots.
inline Vec3 roll_pitch_yaw(const Quat& q) {
  const double sinp = std::clamp(2.0 * (q.w() * q.y() - q.z() * q.x()), -1.0, 1.0);
  return {std::atan2(2.0 * (q.w() * q.x() + q.y() * q.z()),
                     1.0 - 2.0 * (q.x() * q.x() + q.y() * q.y())),
          std::asin(sinp), yaw_of(q)};
}

/// Rotation about the world z axis by yaw (rad), as a quaternion q_WF.
inline Quat yaw_quat(double yaw) {
  return {std::cos(0.5 * yaw), 0.0, 0.0, std::sin(0.5 * yaw)};
}

/// The formation (heading) frame of an attitude, by the swing-twist decomposition about the world
/// z axis: q_WB = q_WF (x) q_FB, where q_WF is a rotation about z and the tilt q_FB has no z
/// component (the smallest rotation taking F's z axis onto the body's). Then
/// q_WF = normalize(w, 0, 0, z). For a level attitude q_WF = q_WB. Undefined only when the body
/// is upside down (w = z = 0), where the identity is returned.
inline Quat heading_of(const Quat& q_WB) {
  const double n = std::sqrt(q_WB.w() * q_WB.w() + q_WB.z() * q_WB.z());
  if (n < 1e-12) return Quat::Identity();
  return {q_WB.w() / n, 0.0, 0.0, q_WB.z() / n};
}

/// R_FB: body vectors into the heading frame. Depends only on the tilt, which an agent knows from
/// gravity, not on its absolute yaw.
inline Mat3 R_FB_of(const Quat& q_WB) {
  return (heading_of(q_WB).conjugate() * q_WB).toRotationMatrix();
}

}  // namespace bsw
