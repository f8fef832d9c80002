// Property tests of the quaternion, rotation and projection algebra on seeded random inputs.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>

#include "bsw/bearing.hpp"
#include "bsw/airframe.hpp"
#include "bsw/sensor.hpp"
#include "bsw/quaternion.hpp"
#include "bsw/rng.hpp"

using namespace bsw;

namespace {
// Draws one per statement (or in a braced list, which is evaluated in order): the order in which
// a function's arguments are evaluated is unspecified, and gcc and clang must test the same inputs.
Quat random_quat(SplitMix64& r) {
  const double w = r.normal(), x = r.normal(), y = r.normal(), z = r.normal();
  return Quat(w, x, y, z).normalized();
}
/// Exp(phi) of a rotation vector, written here independently of the code under test.
Quat exp_quat(const Vec3& phi) {
  const double angle = phi.norm();
  if (angle == 0.0) return Quat::Identity();
  const Vec3 v = std::sin(0.5 * angle) * phi / angle;
  return {std::cos(0.5 * angle), v.x(), v.y(), v.z()};
}
Quat negated(const Quat& q) { return {-q.w(), -q.x(), -q.y(), -q.z()}; }
Vec3 random_vec(SplitMix64& r) { return {r.normal(), r.normal(), r.normal()}; }
constexpr int kTrials = 500;
}  // namespace

TEST_CASE("Hamilton product: Q (x) Q^-1 = identity with associativity and unit norm", "[quaternion]") {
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

TEST_CASE("R(Q) of eq. (5) is orthonormal and maps world to body and R(Q_ij) = R(Q_i) R(Q_j)^T", "[quaternion]") {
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

TEST_CASE("S(x) is the cross product and T(Q) gives the Hamilton kinematics 1/2 Q (x) (w 0)", "[quaternion]") {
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

TEST_CASE("Roll pitch yaw round trip (ZYX)", "[quaternion]") {
  SplitMix64 r(16);
  for (int k = 0; k < kTrials; ++k) {
    const double roll = r.uniform(-3.0, 3.0), pitch = r.uniform(-1.5, 1.5), yaw = r.uniform(-3.0, 3.0);
    const Quat q = Quat(Eigen::AngleAxisd(yaw, Vec3::UnitZ())) * Quat(Eigen::AngleAxisd(pitch, Vec3::UnitY())) *
                   Quat(Eigen::AngleAxisd(roll, Vec3::UnitX()));
    REQUIRE((roll_pitch_yaw(q) - Vec3(roll, pitch, yaw)).norm() < 1e-9);
  }
}

TEST_CASE("Projection P_x: symmetric and idempotent with null space span{x} and eigenvalues {0 1 1}", "[bearing]") {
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

TEST_CASE("Group properties: identity and inverse of a product with R a homomorphism and Q and -Q one rotation", "[quaternion]") {
  SplitMix64 r(18);
  for (int k = 0; k < kTrials; ++k) {
    const Quat a = random_quat(r), b = random_quat(r), c3 = random_quat(r);
    const Vec3 v = random_vec(r);
    REQUIRE((a * Quat::Identity()).coeffs() == a.coeffs());
    REQUIRE((Quat::Identity() * a).coeffs() == a.coeffs());
    REQUIRE((a * b).conjugate().coeffs().isApprox((b.conjugate() * a.conjugate()).coeffs(), 1e-14));
    // paper_R maps world to body, so R(a (x) b) = R(b) R(a) (b is the inner rotation).
    REQUIRE((paper_R(a * b) - paper_R(b) * paper_R(a)).norm() < 1e-14);
    REQUIRE((paper_R(a.conjugate()) - paper_R(a).transpose()).norm() < 1e-15);
    REQUIRE((paper_R(negated(a)) - paper_R(a)).norm() < 1e-15);
    REQUIRE((paper_R(a) * (a * v) - v).norm() < 1e-13 * std::max(1.0, v.norm()));
    // S(R x) = R S(x) R^T: the skew matrix is a rotation-covariant cross product.
    REQUIRE((skew(paper_R(a) * v) - paper_R(a) * skew(v) * paper_R(a).transpose()).norm() < 1e-13 * std::max(1.0, v.norm()));
    // canonical: w >= 0, idempotent, the same rotation, the same for Q and -Q.
    const Quat c = canonical(a);
    REQUIRE(c.w() >= 0.0);
    REQUIRE(canonical(c).coeffs() == c.coeffs());
    REQUIRE(canonical(negated(a)).coeffs() == c.coeffs());
    REQUIRE((paper_R(c) - paper_R(a)).norm() < 1e-15);
    // Relative attitude: Q_ii = I, Q_ji = Q_ij^-1, and Q_ik = Q_k^-1 Q_j Q_j^-1 Q_i = Q_jk (x) Q_ij
    // (up to the canonical sign).
    REQUIRE(relative_attitude(a, a).vec().norm() < 1e-15);
    REQUIRE(relative_attitude(b, a).coeffs().isApprox(canonical(relative_attitude(a, b).conjugate()).coeffs(), 1e-14));
    REQUIRE(canonical(relative_attitude(b, c3) * relative_attitude(a, b)).coeffs().isApprox(relative_attitude(a, c3).coeffs(), 1e-14));
    // Rotations about z form a one-parameter group, and the heading frame respects it.
    const double y1 = r.uniform(-3.0, 3.0), y2 = r.uniform(-3.0, 3.0);
    REQUIRE((yaw_quat(y1) * yaw_quat(y2)).coeffs().isApprox(yaw_quat(y1 + y2).coeffs(), 1e-14));
    REQUIRE(canonical(heading_of(heading_of(a))).coeffs().isApprox(canonical(heading_of(a)).coeffs(), 1e-14));
    REQUIRE(canonical(heading_of(yaw_quat(y1) * a)).coeffs().isApprox(canonical(yaw_quat(y1) * heading_of(a)).coeffs(), 1e-13));
  }
}

TEST_CASE("Exp is a one-parameter group and extrapolate is its flow: x(a + b) = x(a) then b", "[quaternion][dynamics]") {
  // The core has no quaternion exp/log of its own; dynamics' extrapolate applies q (x) Exp(omega dt),
  // so the flow property stands in for manif's and Sophus' exp/log round trip.
  SplitMix64 r(19);
  for (int k = 0; k < kTrials; ++k) {
    const Vec3 w = random_vec(r);
    const double t1 = r.uniform(-2.0, 2.0), t2 = r.uniform(-2.0, 2.0);
    REQUIRE((exp_quat(w * t1) * exp_quat(w * t2)).coeffs().isApprox(exp_quat(w * (t1 + t2)).coeffs(), 1e-13));
    RigidBodyState x;
    x.q_WB = random_quat(r);
    x.omega_B = w;
    x.p_W = random_vec(r);
    x.v_W = random_vec(r);
    const RigidBodyState ab = extrapolate(extrapolate(x, t1), t2), once = extrapolate(x, t1 + t2);
    REQUIRE(canonical(ab.q_WB).coeffs().isApprox(canonical(once.q_WB).coeffs(), 1e-13));
    REQUIRE((ab.p_W - once.p_W).norm() < 1e-13 * std::max(1.0, once.p_W.norm()));
    REQUIRE((once.p_W - (x.p_W + (t1 + t2) * x.v_W)).norm() < 1e-13 * std::max(1.0, once.p_W.norm()));
    REQUIRE(canonical(once.q_WB).coeffs().isApprox(canonical(x.q_WB * exp_quat(w * (t1 + t2))).coeffs(), 1e-13));
    REQUIRE(ab.omega_B == w);
  }
}

TEST_CASE("Quaternion rates against central finite differences: Q_dot and R(Q)_dot and the relative kinematics (9)-(10)", "[quaternion]") {
  // Along Q(t) = Q_0 (x) Exp(omega t), the exact solution of Q_dot = 1/2 Q (x) (omega, 0) for a
  // constant body rate, at random times. Central differences with h = 1e-5: truncation
  // h^2/6 |d3Q/dt3| <= h^2/6 (|omega|/2)^3 < 2e-10 for |omega| < 5 (< 3e-9 for R, whose third
  // derivative carries |omega|^3, and for Q_ij, which carries (|omega_i| + |omega_j|)^3 / 8);
  // rounding eps / h ~ 2e-11. The tolerance is 1e-8.
  SplitMix64 r(20);
  const double h = 1e-5;
  double worst = 0.0;
  for (int k = 0; k < kTrials; ++k) {
    const Quat qi0 = random_quat(r), qj0 = random_quat(r);
    const Vec3 wi = random_vec(r), wj = random_vec(r);
    const double t = r.uniform(-3.0, 3.0);
    const auto qi = [&](double s) { return Quat(qi0 * exp_quat(wi * s)); };
    const auto qj = [&](double s) { return Quat(qj0 * exp_quat(wj * s)); };
    // Q_dot = 1/2 T(Q) omega = 1/2 Q (x) (omega, 0), eq. (6)
    const Eigen::Vector4d fd_q = (qi(t + h).coeffs() - qi(t - h).coeffs()) / (2.0 * h);
    worst = std::max(worst, (fd_q - quat_derivative_coeffs(qi(t), wi)).norm());
    REQUIRE((fd_q - quat_derivative_coeffs(qi(t), wi)).norm() < 1e-8);
    REQUIRE((fd_q - 0.5 * paper_T(qi(t)) * wi).norm() < 1e-8);
    // R(Q)_dot = -S(omega) R(Q): the world, seen from the body, turns at -omega.
    const Mat3 fd_R = (paper_R(qi(t + h)) - paper_R(qi(t - h))) / (2.0 * h);
    worst = std::max(worst, (fd_R + skew(wi) * paper_R(qi(t))).norm());
    REQUIRE((fd_R + skew(wi) * paper_R(qi(t))).norm() < 1e-8);
    // (9)-(10): Q_ij = Q_j^-1 (x) Q_i moves at omega_ij = omega_i - R(Q_ij) omega_j.
    const auto qij = [&](double s) { return Quat(qj(s).conjugate() * qi(s)); };
    REQUIRE(relative_attitude(qi(t), qj(t)).coeffs().isApprox(canonical(qij(t)).coeffs(), 1e-15));
    const Vec3 w_ij = wi - paper_R(qij(t)) * wj;
    const Eigen::Vector4d fd_qij = (qij(t + h).coeffs() - qij(t - h).coeffs()) / (2.0 * h);
    worst = std::max(worst, (fd_qij - quat_derivative_coeffs(qij(t), w_ij)).norm());
    REQUIRE((fd_qij - quat_derivative_coeffs(qij(t), w_ij)).norm() < 1e-8);
    // extrapolate's derivative at dt = 0 is the same rate.
    RigidBodyState x;
    x.q_WB = qi(t);
    x.omega_B = wi;
    const Eigen::Vector4d fd_x = (extrapolate(x, h).q_WB.coeffs() - extrapolate(x, -h).q_WB.coeffs()) / (2.0 * h);
    REQUIRE((fd_x - quat_derivative_coeffs(qi(t), wi)).norm() < 1e-8);
  }
  INFO("worst |fd - closed form| " << worst);
  CHECK(worst < 1e-8);
}
