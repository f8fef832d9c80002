// The control laws of Sial et al. (Drones 2022), each a pure step of an agent's own state, its
// local measurements of its neighbours and its parameters. The in-process simulator and the agent
// process both call AgentController::step with inputs built by the same functions.
#pragma once

#include <optional>
#include <variant>
#include <vector>

#include "bsw/quadrotor.hpp"
#include "bsw/quaternion.hpp"

namespace bsw {

enum class Role { leader, follower };

/// Gains of the translational laws.
struct FormationGains {
  double kp = 0.5;  ///< position gain k_p [1/s^2]
  double kv = 2.0;  ///< velocity gain k_v [1/s]
  /// Gain on the neighbours' communicated accelerations v_dot_j in (22); 1 is the paper's law.
  /// Below 1 it shortens the lag of the feed-forward loop at the cost of a tracking error while
  /// the leaders accelerate.
  double accel_feedforward = 1.0;
  /// The rotating-frame terms (followers, this project's extension of (22), off in the paper's
  /// reproduction): relative velocity and acceleration taken in the formation frame that turns
  /// with the agent's own heading rate (follower_accel_F).
  bool rotating_frame = false;
};

/// Gains of the attitude laws (34) and of leader tracking.
struct AttitudeGains {
  double kq = 1.0;   ///< k_q [1/s^2]
  double kw = 10.0;  ///< k_omega [1/s]
  /// Followers' gain on their neighbours' angular accelerations (this project's extension of
  /// (34), which has none: 0, the paper's law). At 1 a follower adds the weighted mean of its
  /// neighbours' angular accelerations, estimated from their broadcast body rates, so that a
  /// formation whose leaders turn faster and faster needs no synchronization error to follow
  /// (sync_angular_accel). Leaders never use it: their reference carries the turn's own.
  double accel_feedforward = 0.0;
};

/// What an agent knows about itself from its own IMU and attitude estimate.
struct OwnState {
  Quat q_WB = Quat::Identity();   ///< attitude, body to world
  Vec3 omega_B = Vec3::Zero();    ///< body angular velocity [rad/s]
  /// Its own velocity, world frame [m/s], from its odometry (in simulation the airframe's). The
  /// paper's laws never use it: only the safe hold of a follower that hears no neighbour does.
  Vec3 v_W = Vec3::Zero();
  /// Its heading rate psi_dot [rad/s] (quadrotor.hpp heading_rate of its gyro's reading) and the
  /// heading acceleration its last command asked for [rad/s^2]: the formation frame's rotation,
  /// as the agent knows it. Used only by the rotating-frame terms.
  double heading_rate = 0.0;
  double heading_accel = 0.0;
};

/// Agent i's local measurement of neighbour j, all in i's body frame B_i.
struct RelativeMeasurement {
  Vec3 bearing_B = Vec3::UnitX();      ///< g_ij, unit bearing from i towards j, in B_i
  double range_m = 1.0;                ///< |p_j - p_i| [m]
  Vec3 rel_velocity_B = Vec3::Zero();  ///< v_j - v_i (world-frame difference) in B_i [m/s]
  Quat q_ij = Quat::Identity();        ///< relative attitude Q_j^-1 (x) Q_i, canonical
};

/// What neighbour j communicates about itself.
struct NeighborBroadcast {
  Vec3 omega_B = Vec3::Zero();  ///< omega_j in B_j [rad/s]
  Vec3 accel_B = Vec3::Zero();  ///< v_dot_j (world-frame acceleration) in B_j [m/s^2]
};

/// Everything agent i uses of neighbour j in one step.
struct NeighborInput {
  RelativeMeasurement meas;
  NeighborBroadcast msg;
  bool valid = true;  ///< false when this step has no fresh data of j
  /// j's angular acceleration in B_j [rad/s^2], the difference of its last two broadcast body
  /// rates over the steps between them (AgentRuntime); used only by the attitude feed-forward.
  Vec3 omega_dot_B = Vec3::Zero();
  bool has_omega_dot = false;  ///< false until two of j's broadcasts have come
};

/// The time-varying reference that only leaders receive (Assumption 2).
struct LeaderReference {
  Vec3 p_W = Vec3::Zero();          ///< position [m]
  Vec3 v_W = Vec3::Zero();          ///< velocity [m/s]
  Vec3 a_W = Vec3::Zero();          ///< acceleration [m/s^2]
  Quat q_WD = Quat::Identity();     ///< desired attitude Q_d (formation orientation R_d)
  Vec3 omega_D = Vec3::Zero();      ///< omega_d in the desired frame [rad/s]
  Vec3 domega_D = Vec3::Zero();     ///< d/dt omega_d [rad/s^2]
};

/// A leader's own navigation solution in the world frame (only leaders have one).
struct LeaderNavigation {
  Vec3 p_W = Vec3::Zero();
  Vec3 v_W = Vec3::Zero();
};

/// The parameters of one agent's controller, fixed for a run.
struct ControllerParams {
  Role role = Role::follower;
  Mat3 inertia = Mat3::Identity();  ///< J_i [kg m^2]
  FormationGains formation;         ///< followers: law (22); leaders: reference tracking
  AttitudeGains sync;               ///< law (34)
  AttitudeGains tracking;           ///< leaders: tracking of Q_d, omega_d
  /// Per neighbour, in the order of the inputs: g*_ij in the formation frame, its projection
  /// P_{g*ij}, and the weight a_ij.
  std::vector<Vec3> g_star_F;
  std::vector<Mat3> p_star_F;
  std::vector<double> weight;
  Mat3 xi_inv_F = Mat3::Identity();  ///< xi_i^-1 over all neighbours (Lemma 1)
  /// Set for a thrust-coupled quadrotor (model (6)): the laws' outputs go through the cascade of
  /// quadrotor.hpp and the command is a ThrustTorque; synchronization acts on the heading only.
  /// Unset: the double integrator's AccelerationTorque, with (34) on the whole attitude.
  std::optional<QuadrotorParams> quadrotor;
  double mass_kg = 1.0;  ///< m [kg]; used by the quadrotor's cascade only
};

/// Builds the per-neighbour constants and xi_i^-1 from the desired bearings.
ControllerParams make_params(Role role, const Mat3& inertia, const FormationGains& formation,
                             const AttitudeGains& sync, const AttitudeGains& tracking,
                             const std::vector<Vec3>& g_star_F, const std::vector<double>& weight);

/// What a follower does while the bearings it has cannot place it (StepStatus::hold):
/// `coast`, no translational command, for short gaps (a lossy link's bursts: the velocity it has
/// is the formation's); `safe`, the safe hold of follower_accel_F, once the gap has lasted
/// (AgentRuntime: kCoastLimit_s).
enum class HoldMode { coast, safe };

/// One step's inputs. `neighbors` is in the order of ControllerParams' per-neighbour vectors.
struct ControllerInputs {
  OwnState own;
  const std::vector<NeighborInput>* neighbors = nullptr;
  const LeaderReference* reference = nullptr;   ///< leaders only
  const LeaderNavigation* navigation = nullptr; ///< leaders only
  HoldMode hold = HoldMode::coast;              ///< followers only
};

enum class StepStatus {
  ok,        ///< every input was used
  degraded,  ///< some neighbours were missing: a follower's xi_i was recomputed over the rest, a
             ///< leader's (34) ran over the rest
  hold,      ///< the bearings left do not determine the follower (xi_i singular over them, or
             ///< none left): it coasts, then holds safely (HoldMode, follower_accel_F)
};

/// The command of the double integrator with rigid-body attitude (airframe.hpp): the laws'
/// outputs as the paper writes them.
struct AccelerationTorque {
  Vec3 accel_F = Vec3::Zero();   ///< commanded acceleration u_i in the formation frame [m/s^2]
  Vec3 torque_B = Vec3::Zero();  ///< tau_i from (34) [N m]
};

/// What a controller commands an airframe: the double integrator's acceleration and torque, or
/// the quadrotor's collective thrust and torque (quadrotor.hpp).
using Command = std::variant<AccelerationTorque, ThrustTorque>;

/// The output of one step, held by the airframe over the next control period.
struct ControllerOutput {
  Command command;
  Vec3 angular_accel_B = Vec3::Zero();  ///< commanded omega_dot_i [rad/s^2]
  /// The heading acceleration the command asks [rad/s^2]: the quadrotor's psi_ddot (the heading
  /// form of (34), and tracking), the double integrator's world-z component of omega_dot_i. The
  /// rotating-frame terms take it as the formation frame's angular acceleration the next step
  /// (not the quadrotor's whole omega_dot, whose tilt part would feed the demand back on itself).
  double heading_accel = 0.0;
  /// The translational law's acceleration u_i in the formation frame, before any limit [m/s^2]
  /// (for the double integrator the command's accel_F).
  Vec3 accel_demand_F = Vec3::Zero();
  /// The acceleration the command asks of the airframe after the cascade's thrust range and tilt
  /// limit (quadrotor: f / m + g e3 of step 1), formation frame [m/s^2]; the double integrator's
  /// equals accel_demand_F.
  Vec3 accel_limited_F = Vec3::Zero();
  StepStatus status = StepStatus::ok;
  /// The acceleration-and-torque command (throws std::bad_variant_access for another kind).
  const AccelerationTorque& accel_torque() const { return std::get<AccelerationTorque>(command); }
};

/// Law (22) in i's formation frame F_i:
/// u_i = -xi_i^-1 sum_j P_{g*ij} [k_p (p_i - p_j) + k_v (v_i - v_j) - v_dot_j].
/// With FormationGains::rotating_frame (the project's extension), the formation frame turning at
/// Omega = psi_dot e3 (the agent's own heading rate), a formation that rotates rigidly has
/// d/dt (p_i - p_j) = Omega x (p_i - p_j) and v_dot_i = v_dot_j + Omega x (v_i - v_j) +
/// Omega_dot x (p_i - p_j), and the law becomes
/// u_i = -xi_i^-1 sum_j P_{g*ij} [k_p r + k_v (v_ij - Omega x r) - v_dot_j - Omega x v_ij - Omega_dot x r],
/// r = p_i - p_j, v_ij = v_i - v_j: it damps the velocity relative to the turning frame instead
/// of towards zero, and feeds the rotation's acceleration forward. With Omega = 0 it is (22).
/// p_i - p_j = -range * bearing and v_i - v_j = -rel_velocity, rotated from B_i into F_i with
/// R_FB (the tilt); v_dot_j is rotated from B_j into B_i with R(Q_ij).
///
/// With neighbours missing, the sum runs over the rest and xi_i over their bearings (degraded),
/// as long as xi_i stays nonsingular (Lemma 1). When it does not, the follower cannot be placed
/// from what is left: with HoldMode::coast it gets no command, and with HoldMode::safe it holds
/// (the project's safe state; the paper has none):
///   u_i = -xi^+ sum_j P_{g*ij} [...] + N (1/n) sum_j [k_v (v_j - v_i) + v_dot_j],
/// the sum over the n neighbours left, xi^+ the pseudo-inverse of their xi and N the projection on
/// its null space: (22) in the directions their bearings still see, and in the others it flies
/// with them, matching their velocity, so that its distances there stop changing. With no
/// neighbour left it brakes to hover on its own velocity, u_i = -k_v v_i. The heading goes on
/// synchronizing with whoever is left (34).
Vec3 follower_accel_F(const ControllerParams& p, const OwnState& own, const std::vector<NeighborInput>& nbrs,
                      HoldMode hold, StepStatus* status);

/// Leader tracking of the reference: u = a_ref + k_p (p_ref - p) + k_v (v_ref - v), world frame.
Vec3 leader_accel_W(const FormationGains& g, const LeaderNavigation& nav, const LeaderReference& ref);

/// Law (34) as an angular acceleration: -sum_j a_ij [k_q q_ij + k_omega (omega_i - omega_j)].
Vec3 sync_angular_accel(const ControllerParams& p, const OwnState& own,
                        const std::vector<NeighborInput>& nbrs);

/// Leader attitude tracking of Q_d(t), omega_d(t) ((29)-(33)): with Q~ = Q_d^-1 (x) Q_i and
/// omega~ = omega_i - R(Q~) omega_d, omega~_dot = -k_q q~ - k_omega omega~ (plus synchronization).
Vec3 tracking_angular_accel(const AttitudeGains& g, const OwnState& own, const LeaderReference& ref);

/// The heading form of (34) for a quadrotor (quadrotor.hpp, step 4): psi_ddot_i =
/// -sum_j a_ij [k_q sin((psi_i - psi_j)/2) + k_omega (psi_dot_i - psi_dot_j)]. Agent i needs no
/// absolute heading: psi_i - psi_j and psi_dot_j come from the measured Q_ij, its own tilt and
/// j's broadcast body rate.
double heading_sync_accel(const ControllerParams& p, const OwnState& own, const std::vector<NeighborInput>& nbrs);

/// A leader quadrotor's tracking of Q_d's heading: psi_ddot_d - k_q sin((psi_i - psi_d)/2) -
/// k_omega (psi_dot_i - psi_dot_d), with psi_ddot_d the world-z part of Q_d's angular
/// acceleration (exact for a Q_d that turns about z, as every schedule here does).
double heading_tracking_accel(const AttitudeGains& g, const OwnState& own, const LeaderReference& ref);

/// tau = S(omega) J omega + J omega_dot: the torque that realises omega_dot for any J (34).
inline Vec3 torque_for(const Mat3& J, const Vec3& omega_B, const Vec3& omega_dot_B) {
  return omega_B.cross(J * omega_B) + J * omega_dot_B;
}

/// One controller step of agent i. Pure: the same inputs give the same output, bit for bit.
ControllerOutput step(const ControllerParams& p, const ControllerInputs& in);

}  // namespace bsw
