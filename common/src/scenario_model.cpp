// The scenario as data (scenario.hpp): the queries and the derived quantities that the laws, the
// simulator and the agent process need, with no YAML reader (the laws' library links no yaml-cpp).
#include <algorithm>
#include <cmath>

#include "bsw/rng.hpp"
#include "bsw/scenario.hpp"

namespace bsw {

int Scenario::index_of(int id) const {
  for (size_t i = 0; i < agents.size(); ++i) {
    if (agents[i].id == id) return static_cast<int>(i);
  }
  return -1;
}

std::vector<bool> Scenario::leader_mask() const {
  std::vector<bool> m;
  for (const auto& a : agents) m.push_back(a.role == Role::leader);
  return m;
}

LinkParams link_params(const Scenario& s, int receiver_id, int sender_id) {
  LinkParams p = s.link;
  for (const EdgeLinkFaults& e : s.link_edges) {
    if (e.from == sender_id && e.to == receiver_id) p.faults = e.faults;
  }
  return p;
}

int max_link_delay_periods(const Scenario& s) {
  int d = s.link.faults.delay_periods;
  for (const EdgeLinkFaults& e : s.link_edges) d = std::max(d, e.faults.delay_periods);
  return d;
}

std::vector<RigidBodyState> initial_states(const Scenario& s) {
  std::vector<RigidBodyState> x(s.agents.size());
  const FormationState f0 = evaluate(s.schedule, 0.0);
  for (size_t i = 0; i < s.agents.size(); ++i) {
    const AgentSpec& a = s.agents[i];
    SplitMix64 rng(s.seed, static_cast<std::uint64_t>(a.id));
    const Vec3 target = f0.origin + f0.scale * (f0.orientation() * (s.shape_W0[i] - s.shape_W0[static_cast<size_t>(s.anchor)]));
    if (a.initial.random_position) {
      // One draw per statement: the order in which a constructor's arguments are evaluated is
      // unspecified in C++ (gcc goes right to left, clang left to right), and the draws must be
      // x, y, z on every compiler.
      const double d = a.initial.position_spread_m;
      const double dx = rng.uniform(-d, d);
      const double dy = rng.uniform(-d, d);
      const double dz = rng.uniform(-d, d);
      x[i].p_W = target + Vec3(dx, dy, dz);
    } else {
      x[i].p_W = a.initial.position_W;
    }
    x[i].v_W = a.initial.velocity_W;
    Quat q = a.initial.q_WB;
    if (a.initial.attitude_spread_rad > 0.0) {
      // A uniformly distributed axis (normalised Gaussian) and an angle uniform in [0, spread].
      // Drawn in sequence, as the position above.
      const double ax = rng.normal();
      const double ay = rng.normal();
      const double az = rng.normal();
      const Vec3 axis = Vec3(ax, ay, az).normalized();
      const double angle = rng.uniform(0.0, a.initial.attitude_spread_rad);
      q = Quat(Eigen::AngleAxisd(angle, axis)) * q;
    }
    x[i].q_WB = canonical(q.normalized());
    x[i].omega_B = a.initial.omega_B;
  }
  return x;
}

ControllerParams controller_params(const Scenario& s, int index) {
  const AgentSpec& a = s.agents[static_cast<size_t>(index)];
  std::vector<Vec3> g;
  std::vector<double> w;
  for (const auto& nb : s.graph.neighbors(index)) {
    g.push_back(directed_bearing(nb, s.edge_bearings_F));
    w.push_back(nb.weight);
  }
  const bool leader = a.role == Role::leader;
  ControllerParams p = make_params(a.role, a.airframe.inertia, leader ? s.leader_position : s.formation, s.sync,
                                   s.leader_attitude, g, w);
  p.mass_kg = a.airframe.mass_kg;
  if (s.dynamics == Dynamics::quadrotor) p.quadrotor = a.airframe.quadrotor;
  return p;
}

Vec3 leader_offset_F(const Scenario& s, int index) {
  return s.shape_W0[static_cast<size_t>(index)] - s.shape_W0[static_cast<size_t>(s.anchor)];
}

}  // namespace bsw
