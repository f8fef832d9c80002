// Property tests of the quaternion, rotation and projection algebra on seeded random inputs.
#include <catch2/catch.hpp>

#include "bsw/bearing.hpp"
#include "bsw/quaternion.hpp"
#include "bsw/rng.hpp"

using namespace bsw;

namespace {
Quat random_quat(SplitMix64& r) {
  Quat q(r.normal(), r.normal(), r.normal(), r.normal());
  return q.normalized();
}
Vec3 random_vec(SplitMix64& r) { return {r.normal(), r.normal(), r.normal()}; }
constexpr int kTrials = 500;
}  // namespace

TEST_CASE("Hamilton product: Q (x) Q^-1 = identity, associativity, unit norm", "[quaternion]") {
  SplitMix64 r(11);
  for (int k = 0; k < kTrials; ++k) {
    const Quat a = random_quat(r), b = random_quat(r), c = random_quat(r);
    const Quat e = a * a.conjugate();
    REQUIRE(std::abs(e.w() - 1.0) < 1e-15);
    REQUIRE(e.vec().norm() < 1e-15);
    REQUIRE(((a * b) * c).coeffs().isApprox((a * (b * c)).coeffs(), 1e-14));
    REQUIRE(std::abs((a * b).norm() - 1.0) < 1e-14);
    // The paper's product formula, written out: (q1, n1)(q2, n2) = (n1 q2 + n2 q1 + q1 x q2, n1 n2 - q1.q2).
    const Quat p = a * b;
    const Vec3 v = a.w() * b.vec() + b.w() * a.vec() + a.vec().cross(b.vec());
    REQUIRE((p.vec() - v).norm() < 1e-15);
    REQUIRE(std::abs(p.w() - (a.w() * b.w() - a.vec().dot(b.vec()))) < 1e-15);
  }
}

TEST_CASE("R(Q) of eq. (5) is orthonormal, maps world to body, and R(Q_ij) = R(Q_i) R(Q_j)^T", "[quaternion]") {
  SplitMix64 r(12);
  for (int k = 0; k < kTrials; ++k) {
    const Quat qi = random_quat(r), qj = random_quat(r);
    const Mat3 R = paper_R(qi);
    REQUIRE((R * R.transpose() - Mat3::Identity()).norm() < 1e-14);
    REQUIRE(std::abs(R.determinant() - 1.0) < 1e-14);
    // Eq. (5) written out: (eta^2 - q.q) I + 2 q q^T - 2 eta S(q).
    const Mat3 R5 = (qi.w() * qi.w() - qi.vec().squaredNorm()) * Mat3::Identity() +
                    2.0 * qi.vec() * qi.vec().transpose() - 2.0 * qi.w() * skew(qi.vec());
    REQUIRE((R - R5).norm() < 1e-14);
    // World to body: a world vector v_W appears in the body frame as q^-1 v_W.
    const Vec3 v = random_vec(r);
    REQUIRE((R * v - qi.conjugate() * v).norm() < 1e-13);
    const Quat qij = relative_attitude(qi, qj);
    REQUIRE(qij.w() >= 0.0);
    REQUIRE((paper_R(qij) - paper_R(qi) * paper_R(qj).transpose()).norm() < 1e-13);
    // The vector part of Q is its rotation axis: R(Q) q = q.
    REQUIRE((paper_R(qij) * qij.vec() - qij.vec()).norm() < 1e-14);
  }
}

TEST_CASE("Canonical sign: Q and -Q give the same relative attitude", "[quaternion]") {
  SplitMix64 r(13);
  for (int k = 0; k < kTrials; ++k) {
    const Quat qi = random_quat(r), qj = random_quat(r);
    const Quat neg(-qi.w(), -qi.x(), -qi.y(), -qi.z());
    REQUIRE(relative_attitude(qi, qj).coeffs().isApprox(relative_attitude(neg, qj).coeffs(), 1e-15));
  }
}

TEST_CASE("S(x) is the cross product, T(Q) gives the Hamilton kinematics 1/2 Q (x) (w, 0)", "[quaternion]") {
  SplitMix64 r(14);
  for (int k = 0; k < kTrials; ++k) {
    const Vec3 x = random_vec(r), y = random_vec(r);
    REQUIRE((skew(x) * y - x.cross(y)).norm() < 1e-14);
    REQUIRE((skew(x) + skew(x).transpose()).norm() == 0.0);
    const Quat q = random_quat(r);
    const Quat p = q * Quat(0.0, x.x(), x.y(), x.z());
    const Eigen::Vector4d d = quat_derivative_coeffs(q, x);
    REQUIRE((d - 0.5 * p.coeffs()).norm() < 1e-14);
    REQUIRE((d - 0.5 * paper_T(q) * x).norm() < 1e-14);
    // The derivative is tangent to the unit sphere.
    REQUIRE(std::abs(d.dot(q.coeffs())) < 1e-14);
  }
}

TEST_CASE("Heading frame: q_WB = q_WF (x) q_FB with q_WF about z and a tilt without z component", "[quaternion]") {
  SplitMix64 r(15);
  for (int k = 0; k < kTrials; ++k) {
    const Quat q = random_quat(r);
    const Quat h = heading_of(q);
    REQUIRE(h.x() == 0.0);
    REQUIRE(h.y() == 0.0);
    const Quat tilt = h.conjugate() * q;
    REQUIRE(std::abs(tilt.z()) < 1e-14);
    REQUIRE((h * tilt).coeffs().isApprox(q.coeffs(), 1e-14));
    // R_FB does not depend on the yaw: turning the body about world z leaves it unchanged.
    const Quat turned = yaw_quat(r.uniform(-3.0, 3.0)) * q;
    REQUIRE((R_FB_of(turned) - R_FB_of(q)).norm() < 1e-12);
  }
  // A level attitude is its own heading, and yaw_of inverts yaw_quat.
  for (const double yaw : {-3.0, -1.0, 0.0, 0.5, 2.0, 3.1}) {
    REQUIRE(canonical(heading_of(yaw_quat(yaw))).coeffs().isApprox(canonical(yaw_quat(yaw)).coeffs(), 1e-15));
    REQUIRE(std::abs(yaw_of(yaw_quat(yaw)) - yaw) < 1e-14);
  }
}

TEST_CASE("Roll, pitch, yaw round trip (ZYX)", "[quaternion]") {
  SplitMix64 r(16);
  for (int k = 0; k < kTrials; ++k) {
    const double roll = r.uniform(-3.0, 3.0), pitch = r.uniform(-1.5, 1.5), yaw = r.uniform(-3.0, 3.0);
    const Quat q = Quat(Eigen::AngleAxisd(yaw, Vec3::UnitZ())) * Quat(Eigen::AngleAxisd(pitch, Vec3::UnitY())) *
                   Quat(Eigen::AngleAxisd(roll, Vec3::UnitX()));
    REQUIRE((roll_pitch_yaw(q) - Vec3(roll, pitch, yaw)).norm() < 1e-9);
  }
}

TEST_CASE("Projection P_x: symmetric, idempotent, null space span{x}, eigenvalues {0, 1, 1}", "[bearing]") {
  SplitMix64 r(17);
  for (int k = 0; k < kTrials; ++k) {
    const Vec3 x = random_vec(r) * r.uniform(0.1, 10.0);
    const Mat3 p = projection(x);
    REQUIRE((p - p.transpose()).norm() < 1e-15);
    REQUIRE((p * p - p).norm() < 1e-14);
    REQUIRE((p * x).norm() < 1e-13 * x.norm());
    REQUIRE(std::abs(p.trace() - 2.0) < 1e-14);
    REQUIRE((projection(-3.0 * x) - p).norm() < 1e-14);
  }
}
