#include "bsw/control.hpp"

#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include "bsw/bearing.hpp"

namespace bsw {

namespace {
// xi_i is singular when all of i's bearings are collinear (Lemma 1); below this smallest
// eigenvalue the inverse is not used.
constexpr double kXiMinEigenvalue = 1e-9;

bool invert_xi(const Mat3& xi, Mat3* inv) {
  Eigen::SelfAdjointEigenSolver<Mat3> es(xi, Eigen::EigenvaluesOnly);
  if (es.eigenvalues()(0) < kXiMinEigenvalue) return false;
  *inv = xi.inverse();
  return true;
}
}  // namespace

ControllerParams make_params(Role role, const Mat3& inertia, const FormationGains& formation,
                             const AttitudeGains& sync, const AttitudeGains& tracking,
                             const std::vector<Vec3>& g_star_F, const std::vector<double>& weight) {
  if (g_star_F.size() != weight.size()) throw std::invalid_argument("make_params: size mismatch");
  ControllerParams p;
  p.role = role;
  p.inertia = inertia;
  p.formation = formation;
  p.sync = sync;
  p.tracking = tracking;
  p.g_star_F = g_star_F;
  p.weight = weight;
  Mat3 xi = Mat3::Zero();
  for (const Vec3& g : g_star_F) {
    p.p_star_F.push_back(projection(g));
    xi += p.p_star_F.back();
  }
  if (role == Role::follower && !invert_xi(xi, &p.xi_inv_F)) {
    throw std::invalid_argument("make_params: xi_i is singular (collinear bearings, Lemma 1)");
  }
  return p;
}

Vec3 follower_accel_F(const ControllerParams& p, const OwnState& own, const std::vector<NeighborInput>& nbrs,
                      HoldMode hold, StepStatus* status) {
  const FormationGains& g = p.formation;
  const Mat3 R_FB = R_FB_of(own.q_WB);
  Vec3 sum = Vec3::Zero();
  bool all_valid = true;
  for (size_t k = 0; k < nbrs.size(); ++k) {
    const NeighborInput& nb = nbrs[k];
    if (!nb.valid) {
      all_valid = false;
      continue;
    }
    const RelativeMeasurement& m = nb.meas;
    // k_p (p_i - p_j) + k_v (v_i - v_j) - v_dot_j, first in B_i.
    const Vec3 a_j_B = m.q_ij.conjugate() * nb.msg.accel_B;  // R(Q_ij) a_j: B_j -> B_i
    const Vec3 w_B = -(g.kp * m.range_m) * m.bearing_B - g.kv * m.rel_velocity_B -
                     g.accel_feedforward * a_j_B;
    if (!g.rotating_frame) {
      sum += p.p_star_F[k] * (R_FB * w_B);
      continue;
    }
    // The rotating-frame terms (control.hpp), in F_i: Omega = psi_dot e3.
    const Vec3 r_F = R_FB * (-m.range_m * m.bearing_B);  // p_i - p_j
    const Vec3 v_F = R_FB * (-m.rel_velocity_B);         // v_i - v_j
    const Vec3 omega_F(0.0, 0.0, own.heading_rate), omega_dot_F(0.0, 0.0, own.heading_accel);
    const Vec3 w_F = R_FB * w_B - g.kv * omega_F.cross(r_F) - omega_F.cross(v_F) - omega_dot_F.cross(r_F);
    sum += p.p_star_F[k] * w_F;
  }
  if (all_valid) {
    *status = StepStatus::ok;
    return -(p.xi_inv_F * sum);
  }
  // Some neighbours missing: (22) over the rest, if their bearings still span (Lemma 1).
  Mat3 xi_valid = Mat3::Zero();
  for (size_t k = 0; k < nbrs.size(); ++k) {
    if (nbrs[k].valid) xi_valid += p.p_star_F[k];
  }
  Mat3 inv;
  if (invert_xi(xi_valid, &inv)) {
    *status = StepStatus::degraded;
    return -(inv * sum);
  }
  *status = StepStatus::hold;
  if (hold == HoldMode::coast) return Vec3::Zero();
  // The safe hold (control.hpp): (22) where the bearings left see, velocity matching elsewhere.
  Vec3 match = Vec3::Zero();
  int n = 0;
  for (const NeighborInput& nb : nbrs) {
    if (!nb.valid) continue;
    const Vec3 a_j_B = nb.meas.q_ij.conjugate() * nb.msg.accel_B;
    match += R_FB * (g.kv * nb.meas.rel_velocity_B + g.accel_feedforward * a_j_B);
    ++n;
  }
  if (n == 0) return -g.kv * (R_FB * (own.q_WB.conjugate() * own.v_W));  // brake to hover
  Eigen::SelfAdjointEigenSolver<Mat3> es(xi_valid);
  Mat3 pinv = Mat3::Zero(), null = Mat3::Zero();
  for (int e = 0; e < 3; ++e) {
    const Vec3 v = es.eigenvectors().col(e);
    const double lambda = es.eigenvalues()(e);
    if (lambda < kXiMinEigenvalue) {
      null += v * v.transpose();
    } else {
      pinv += v * v.transpose() / lambda;
    }
  }
  return -(pinv * sum) + null * (match / n);
}

Vec3 leader_accel_W(const FormationGains& g, const LeaderNavigation& nav, const LeaderReference& ref) {
  return ref.a_W + g.kp * (ref.p_W - nav.p_W) + g.kv * (ref.v_W - nav.v_W);
}

Vec3 sync_angular_accel(const ControllerParams& p, const OwnState& own,
                        const std::vector<NeighborInput>& nbrs) {
  Vec3 sum = Vec3::Zero();
  for (size_t k = 0; k < nbrs.size(); ++k) {
    const NeighborInput& nb = nbrs[k];
    if (!nb.valid) continue;
    // omega_i - omega_j as the paper writes it (components of each body rate): with this
    // difference V of Theorem 2 has V_dot = -k_omega/2 sum a_ij |omega_i - omega_j|^2 <= 0.
    sum += p.weight[k] * (p.sync.kq * nb.meas.q_ij.vec() + p.sync.kw * (own.omega_B - nb.msg.omega_B));
  }
  if (p.sync.accel_feedforward == 0.0 || p.role == Role::leader) return -sum;
  // The feed-forward: the weighted mean of the neighbours' angular accelerations, each in B_i.
  Vec3 ff = Vec3::Zero();
  double w = 0.0;
  for (size_t k = 0; k < nbrs.size(); ++k) {
    const NeighborInput& nb = nbrs[k];
    if (!nb.valid || !nb.has_omega_dot) continue;
    ff += p.weight[k] * (nb.meas.q_ij.conjugate() * nb.omega_dot_B);  // R(Q_ij): B_j -> B_i
    w += p.weight[k];
  }
  return w > 0.0 ? Vec3(p.sync.accel_feedforward * ff / w - sum) : Vec3(-sum);
}

Vec3 tracking_angular_accel(const AttitudeGains& g, const OwnState& own, const LeaderReference& ref) {
  const Quat q_err = relative_attitude(own.q_WB, ref.q_WD);  // Q~ = Q_d^-1 (x) Q_i
  const Mat3 R_err = paper_R(q_err);                         // desired frame -> body
  const Vec3 omega_d_B = R_err * ref.omega_D;
  const Vec3 omega_err = own.omega_B - omega_d_B;
  // d/dt (R(Q~) omega_d) = -S(omega~) R(Q~) omega_d + R(Q~) omega_d_dot.
  return -g.kq * q_err.vec() - g.kw * omega_err - omega_err.cross(omega_d_B) + R_err * ref.domega_D;
}

double heading_sync_accel(const ControllerParams& p, const OwnState& own, const std::vector<NeighborInput>& nbrs) {
  const Quat q_FB = heading_of(own.q_WB).conjugate() * own.q_WB;  // own tilt, in own heading frame
  const double rate_i = heading_rate(own.q_WB, own.omega_B);
  double sum = 0.0;
  for (size_t k = 0; k < nbrs.size(); ++k) {
    const NeighborInput& nb = nbrs[k];
    if (!nb.valid) continue;
    const Quat q_FBj = q_FB * nb.meas.q_ij.conjugate();  // j's attitude in F_i: q_FiBi q_BiBj
    const double err = heading_error(q_FB, q_FBj);       // sin((psi_i - psi_j) / 2)
    const double rate_j = heading_rate(q_FBj, nb.msg.omega_B);
    sum += p.weight[k] * (p.sync.kq * err + p.sync.kw * (rate_i - rate_j));
  }
  if (p.sync.accel_feedforward == 0.0 || p.role == Role::leader) return -sum;
  // The feed-forward: the weighted mean of the neighbours' heading accelerations, each j's
  // angular acceleration taken into F_i (its heading component; the tilt's rate is neglected).
  double ff = 0.0, w = 0.0;
  for (size_t k = 0; k < nbrs.size(); ++k) {
    const NeighborInput& nb = nbrs[k];
    if (!nb.valid || !nb.has_omega_dot) continue;
    ff += p.weight[k] * (q_FB * nb.meas.q_ij.conjugate() * nb.omega_dot_B).z();
    w += p.weight[k];
  }
  return w > 0.0 ? p.sync.accel_feedforward * ff / w - sum : -sum;
}

double heading_tracking_accel(const AttitudeGains& g, const OwnState& own, const LeaderReference& ref) {
  const double rate_d = heading_rate(ref.q_WD, ref.omega_D);
  const double accel_d = (ref.q_WD * ref.domega_D).z();
  return accel_d - g.kq * heading_error(own.q_WB, ref.q_WD) - g.kw * (heading_rate(own.q_WB, own.omega_B) - rate_d);
}

namespace {

/// The translational law of either role, in the agent's heading frame F (q_WF): (22) for a
/// follower; for a leader the tracking of its reference, whatever its neighbours do (a missing one
/// only leaves the attitude law over the rest, and the status says so).
Vec3 translational_accel_F(const ControllerParams& p, const ControllerInputs& in, const std::vector<NeighborInput>& nbrs,
                           const Quat& q_WF, StepStatus* status) {
  if (p.role == Role::follower) return follower_accel_F(p, in.own, nbrs, in.hold, status);
  if (in.reference == nullptr || in.navigation == nullptr) {
    throw std::invalid_argument("step: a leader needs its reference and navigation");
  }
  for (const NeighborInput& nb : nbrs) {
    if (!nb.valid) *status = StepStatus::degraded;
  }
  return q_WF.conjugate() * leader_accel_W(p.formation, *in.navigation, *in.reference);
}

// The quadrotor's step: the same translational laws, the heading form of (34), the cascade.
ControllerOutput quadrotor_step(const ControllerParams& p, const ControllerInputs& in,
                                const std::vector<NeighborInput>& nbrs) {
  ControllerOutput out;
  const Quat q_WF = heading_of(in.own.q_WB);
  out.accel_demand_F = translational_accel_F(p, in, nbrs, q_WF, &out.status);
  double psi_ddot = heading_sync_accel(p, in.own, nbrs);
  if (p.role == Role::leader) psi_ddot += heading_tracking_accel(p.tracking, in.own, *in.reference);
  const QuadrotorParams& q = *p.quadrotor;
  const Vec3 f_F = limited_thrust_vector_F(q, p.mass_kg, out.accel_demand_F);
  out.accel_limited_F = f_F / p.mass_kg + kGravity * Vec3::UnitZ();
  out.command = cascade(q, p.inertia, q_WF.conjugate() * in.own.q_WB, in.own.omega_B, f_F, psi_ddot,
                        &out.angular_accel_B);
  out.heading_accel = psi_ddot;
  return out;
}

}  // namespace

ControllerOutput step(const ControllerParams& p, const ControllerInputs& in) {
  static const std::vector<NeighborInput> kNone;
  const std::vector<NeighborInput>& nbrs = in.neighbors ? *in.neighbors : kNone;
  if (p.quadrotor) return quadrotor_step(p, in, nbrs);
  // The double integrator: (22) or tracking, and (34) in full.
  ControllerOutput out;
  AccelerationTorque cmd;
  cmd.accel_F = translational_accel_F(p, in, nbrs, heading_of(in.own.q_WB), &out.status);
  Vec3 omega_dot = sync_angular_accel(p, in.own, nbrs);
  if (p.role == Role::leader) omega_dot += tracking_angular_accel(p.tracking, in.own, *in.reference);
  out.angular_accel_B = omega_dot;
  out.heading_accel = (in.own.q_WB * omega_dot).z();
  out.accel_demand_F = out.accel_limited_F = cmd.accel_F;
  cmd.torque_B = torque_for(p.inertia, in.own.omega_B, omega_dot);
  out.command = cmd;
  return out;
}

}  // namespace bsw
