#include "bsw/agent_runtime.hpp"

namespace bsw {

AgentRuntime::AgentRuntime(const Scenario& s, int index, const RigidBodyState& initial)
    : index_(index),
      params_(controller_params(s, index)),
      model_(std::make_unique<PaperModel>(s.agents[static_cast<size_t>(index)].airframe)),
      dt_integration_(1.0 / s.rates.integration_hz),
      substeps_(s.rates.substeps()),
      x_(initial) {
  for (const auto& nb : s.graph.neighbors(index)) neighbors_.push_back(nb.index);
  inputs_.resize(neighbors_.size());
}

void AgentRuntime::step(const std::vector<const RigidBodyState*>& nbr_truth,
                        const std::vector<const NeighborBroadcast*>& nbr_msg,
                        const LeaderReference* reference) {
  for (size_t k = 0; k < neighbors_.size(); ++k) {
    NeighborInput& in = inputs_[k];
    in.valid = nbr_truth[k] != nullptr && nbr_msg[k] != nullptr;
    if (!in.valid) continue;
    in.meas = sense(x_, *nbr_truth[k]);
    in.msg = *nbr_msg[k];
  }
  ControllerInputs ci;
  ci.own = {x_.q_WB, x_.omega_B};
  ci.neighbors = &inputs_;
  LeaderNavigation nav{x_.p_W, x_.v_W};
  if (params_.role == Role::leader) {
    ci.reference = reference;
    ci.navigation = &nav;
  }
  out_ = bsw::step(params_, ci);
  held_ = model_->hold(x_, out_);
  for (int k = 0; k < substeps_; ++k) model_->integrate(x_, held_, dt_integration_);
}

void edge_errors(const Scenario& s, const std::vector<RigidBodyState>& x, const Quat& q_WD,
                 std::vector<EdgeError>* out) {
  const auto& edges = s.graph.edges();
  out->resize(edges.size());
  for (size_t e = 0; e < edges.size(); ++e) {
    const RigidBodyState& xi = x[static_cast<size_t>(edges[e].i)];
    const RigidBodyState& xj = x[static_cast<size_t>(edges[e].j)];
    (*out)[e].bearing = (bearing(xi.p_W, xj.p_W) - q_WD * s.edge_bearings_F[e]).norm();
    (*out)[e].attitude = relative_attitude(xi.q_WB, xj.q_WB).vec().norm();
  }
}

}  // namespace bsw
