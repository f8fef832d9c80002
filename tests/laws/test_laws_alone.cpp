// The laws' library alone (bearingswarm::laws: Eigen, no yaml-cpp, no run folder, no simulator)
// flies a formation: a user who wants only the laws on a flight computer links this much. The
// scenario is built in code, and the agents' loops are driven the way the simulator drives them.
#define CATCH_CONFIG_MAIN
#include <catch2/catch.hpp>

#include <algorithm>
#include <vector>

#include "bsw/agent_loop.hpp"

using namespace bsw;

namespace {

/// Three agents in a triangle, two leaders and a follower, at 200 Hz; the follower starts 0.3 m
/// off its target along each axis.
Scenario triangle() {
  Scenario s;
  s.name = "triangle";
  s.rates.control_hz = 200.0;
  s.rates.integration_hz = 200.0;
  s.duration_s = 30.0;
  for (int id = 1; id <= 3; ++id) {
    AgentSpec a;
    a.id = id;
    a.role = id < 3 ? Role::leader : Role::follower;
    a.initial.random_position = false;
    s.agents.push_back(a);
  }
  s.shape_W0 = {Vec3(0.0, 0.0, -1.0), Vec3(1.0, 0.0, -1.0), Vec3(0.5, 0.8, -1.2)};
  s.graph = Graph(3, {{0, 1, 1.0}, {0, 2, 1.0}, {1, 2, 1.0}});
  for (const Edge& e : s.graph.edges()) {
    s.edge_bearings_F.push_back(bearing(s.shape_W0[static_cast<size_t>(e.i)], s.shape_W0[static_cast<size_t>(e.j)]));
  }
  s.schedule.origin_W = s.shape_W0[0];
  for (size_t i = 0; i < 3; ++i) s.agents[i].initial.position_W = s.shape_W0[i];
  s.agents[2].initial.position_W += Vec3(0.3, -0.3, 0.3);
  return s;
}

}  // namespace

TEST_CASE("laws alone: a follower of two leaders reaches its bearings with no loader and no simulator", "[laws]") {
  const Scenario s = triangle();
  const std::vector<RigidBodyState> x0 = initial_states(s);
  const std::int64_t k_end = static_cast<std::int64_t>(s.duration_s * s.rates.control_hz);
  std::vector<AgentLoop> loops;
  for (int i = 0; i < 3; ++i) loops.emplace_back(s, i, x0[static_cast<size_t>(i)], k_end);
  const FormationState f = evaluate(s.schedule, 0.0);  // the schedule holds still
  const double start_error = (bearing(x0[2].p_W, x0[0].p_W) - s.edge_bearings_F[1] * -1.0).norm();
  std::vector<RigidBodyState> x = x0;
  std::vector<NeighborBroadcast> msg(3);
  while (!loops[0].done()) {
    const std::int64_t k = loops[0].k();
    for (size_t i = 0; i < 3; ++i) msg[i] = loops[i].runtime().broadcast();
    for (size_t i = 0; i < 3; ++i) {
      AgentRuntime& rt = loops[i].runtime();
      for (size_t n = 0; n < rt.neighbors().size(); ++n) {
        const auto j = static_cast<size_t>(rt.neighbors()[n]);
        rt.link(n).deliver_truth(k, x[j]);
        rt.link(n).deliver_broadcast(k, msg[j]);
      }
      if (loops[i].role() == Role::leader) loops[i].reference().deliver(k, leader_reference(f, s.shape_W0[i] - s.shape_W0[0]));
    }
    for (AgentLoop& l : loops) l.step();
    for (size_t i = 0; i < 3; ++i) x[i] = loops[i].runtime().truth();
  }
  CHECK(loops[2].k() == k_end);
  double worst = 0.0;
  for (size_t e = 0; e < s.graph.edges().size(); ++e) {
    const Edge& ed = s.graph.edges()[e];
    worst = std::max(worst, (bearing(x[static_cast<size_t>(ed.i)].p_W, x[static_cast<size_t>(ed.j)].p_W) - s.edge_bearings_F[e]).norm());
  }
  INFO("bearing error: from " << start_error << " to " << worst);
  CHECK(start_error > 0.1);
  CHECK(worst < 1e-3);
  CHECK((x[2].p_W - s.shape_W0[2]).norm() < 1e-3);  // two leaders fix the scale: the target itself
  CHECK(loops[2].health() == LoopHealth::ok);
}
