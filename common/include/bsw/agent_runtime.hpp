// One agent as it runs in a control loop: its simulated airframe, its sensor and its controller.
// The in-process simulator holds one per agent; the agent process holds exactly one. Both call
// the same two methods in the same order each control period:
//   1. broadcast()  what the agent publishes at step k (its body rate at t_k and the
//                   acceleration it held over the previous period), beside its truth();
//   2. step(...)    sense every neighbour (from their truths at t_k), run the controller on those
//                   measurements and on the neighbours' step-k broadcasts, hold the output, and
//                   integrate the plant to t_{k+1} (hold-then-step).
#pragma once

#include <memory>
#include <vector>

#include "bsw/control.hpp"
#include "bsw/dynamics.hpp"
#include "bsw/scenario.hpp"

namespace bsw {

/// Integer control ticks map to time in one way everywhere: t_k = k / control_hz.
inline double tick_time(std::int64_t k, double control_hz) { return static_cast<double>(k) / control_hz; }

class AgentRuntime {
 public:
  AgentRuntime(const Scenario& s, int index, const RigidBodyState& initial);

  int index() const { return index_; }
  Role role() const { return params_.role; }
  /// Neighbour agent indices, in the order step() expects its per-neighbour inputs.
  const std::vector<int>& neighbors() const { return neighbors_; }

  const RigidBodyState& truth() const { return x_; }
  NeighborBroadcast broadcast() const { return make_broadcast(x_, held_); }
  const ControllerOutput& last_output() const { return out_; }
  /// The measurements and messages the last step used, in neighbour order.
  const std::vector<NeighborInput>& last_inputs() const { return inputs_; }

  /// One control period. `nbr_truth[k]` and `nbr_msg[k]` belong to neighbours()[k]; a null truth
  /// marks a neighbour without fresh data this step. `reference` is required for leaders and
  /// ignored for followers.
  void step(const std::vector<const RigidBodyState*>& nbr_truth,
            const std::vector<const NeighborBroadcast*>& nbr_msg, const LeaderReference* reference);

 private:
  int index_;
  ControllerParams params_;
  std::unique_ptr<DynamicsModel> model_;
  double dt_integration_;
  int substeps_;
  std::vector<int> neighbors_;
  RigidBodyState x_;
  HeldCommand held_;
  ControllerOutput out_;
  std::vector<NeighborInput> inputs_;  // reused every step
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
