// One agent as it runs in a control loop, composed of the parts a UAV has:
//
//   neighbour j --(broadcast, truth)--> Link --> Sensor --> controller (step) --> Airframe
//                                          (one per neighbour)   (control.hpp)   (airframe.hpp)
//
// The in-process simulator holds one per agent; the agent process holds exactly one. Both drive
// it the same way each control period k:
//   1. broadcast()       what the agent publishes at step k (its body rate at t_k and the
//                        acceleration its airframe applied over the previous period), beside
//                        its truth();
//   2. link(n).deliver_* each neighbour's step-k broadcast and truth, as they arrive;
//   3. step(k, ref)      take from each link what step k may use (the one stale rule, link.hpp),
//                        sense it, run the controller on the measurements and the broadcasts,
//                        latch the command in the airframe and integrate it to t_{k+1}.
#pragma once

#include <memory>
#include <vector>

#include "bsw/airframe.hpp"
#include "bsw/control.hpp"
#include "bsw/link.hpp"
#include "bsw/scenario.hpp"
#include "bsw/sensor.hpp"

namespace bsw {

/// A follower that cannot be placed by the bearings it has coasts this long, then holds safely
/// (control.hpp, HoldMode): a lossy link's gaps are far shorter, a lost neighbour's is not.
constexpr double kCoastLimit_s = 0.5;

/// What a quadrotor's actuators did in one control period (run folder, actuators.csv): the
/// controller's demands beside what the airframe applied.
struct ActuatorSample {
  Vec3 accel_demand_F = Vec3::Zero();   ///< the law's u_i, formation frame [m/s^2]
  Vec3 accel_limited_F = Vec3::Zero();  ///< after the thrust range and the tilt limit [m/s^2]
  ThrustTorque demand;                  ///< the cascade's command, unclipped
  ThrustTorque applied;                 ///< clipped to the airframe's limits
  double tilt_rad = 0.0;                ///< the airframe's tilt when the command was computed (tilt_of)
};

/// The angle between a body's z axis and the world's [rad], in [0, pi].
double tilt_of(const Quat& q_WB);

/// Integer control ticks map to time in one way everywhere: t_k = k / control_hz.
inline double tick_time(std::int64_t k, double control_hz) { return static_cast<double>(k) / control_hz; }

class AgentRuntime {
 public:
  /// The airframe is the scenario's `dynamics:`, the sensors and the links the scenario's.
  AgentRuntime(const Scenario& s, int index, const RigidBodyState& initial);

  Role role() const { return params_.role; }
  /// Neighbour agent indices, in the order of link() and of the controller's inputs.
  const std::vector<int>& neighbors() const { return neighbors_; }
  /// The link from neighbours()[n] to this agent.
  Link& link(size_t n) { return links_[n]; }

  const RigidBodyState& truth() const { return x_; }
  /// Its body rate as its gyro read it at t_k, and the acceleration its airframe achieved over the
  /// previous period (in B).
  NeighborBroadcast broadcast() const { return {omega_read_, x_.q_WB.conjugate() * airframe_->achieved_accel_W()}; }
  const ControllerOutput& last_output() const { return out_; }
  /// The measurements and messages the last step used, in neighbour order.
  const std::vector<NeighborInput>& last_inputs() const { return inputs_; }
  const Airframe& airframe() const { return *airframe_; }
  /// The last step's demands and what the airframe applied; nothing for an airframe that is not
  /// a quadrotor.
  std::optional<ActuatorSample> actuators() const;

  /// One control period, from t_k to t_{k+1}. `reference` is required for leaders and ignored for
  /// followers.
  void step(std::int64_t k, const LeaderReference* reference);

  /// The airframe takes off again where it is, at rest and level (replacement_state, the rule of
  /// a replacement process), with nothing held: an agent process that was stopped while the swarm
  /// flew on rejoins this way (agent.cpp). Nothing flew the airframe meanwhile.
  void take_off_again();

 private:
  ControllerParams params_;
  Dynamics dynamics_;
  AirframeParams airframe_params_;
  std::unique_ptr<Airframe> airframe_;
  std::vector<Sensor> sensors_;  // one per neighbour, as the links
  Gyro gyro_;
  Vec3 omega_read_;              // the gyro's reading at the current tick
  std::vector<Link> links_;
  double h_;  // control period [s]
  double dt_integration_;
  int substeps_;
  std::vector<int> neighbors_;
  RigidBodyState x_;
  ControllerOutput out_;
  std::vector<NeighborInput> inputs_;  // reused every step
  /// A neighbour's angular acceleration, from the difference of its last two broadcast body rates
  /// (the attitude feed-forward, control.hpp AttitudeGains; a follower's only).
  class NeighborRates {
   public:
    void update(std::int64_t step, const Vec3& omega_B, double h, NeighborInput* in);
   private:
    std::int64_t step_ = -1;
    Vec3 omega_B_ = Vec3::Zero(), omega_dot_B_ = Vec3::Zero();
    bool has_ = false;
  };
  std::vector<NeighborRates> rates_;
  std::int64_t coast_steps_;           // kCoastLimit_s in control steps
  std::int64_t holding_ = 0;           // consecutive steps in StepStatus::hold
  double tilt_ = 0.0;                  // the quadrotor's tilt at the last step's start
};

/// Per-edge errors at one instant, for edge e of the scenario's graph (i < j):
/// bearing_error = |g_ij - R_d(t) g*_ij| (world frame), attitude_error = |vec(Q_ij)|.
struct EdgeError {
  double bearing = 0.0;
  double attitude = 0.0;
};
void edge_errors(const Scenario& s, const std::vector<RigidBodyState>& x, const Quat& q_WD,
                 std::vector<EdgeError>* out);

}  // namespace bsw
