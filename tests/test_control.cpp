// The control laws: frames, Theorem 1's rate, Theorem 2's Lyapunov function, leader tracking.
#include <catch2/catch.hpp>

#include <cmath>

#include "bsw/agent_runtime.hpp"
#include "bsw/bearing.hpp"
#include "bsw/control.hpp"
#include "bsw/airframe.hpp"
#include "bsw/sensor.hpp"
#include "bsw/reference.hpp"
#include "bsw/rng.hpp"
#include "bsw/scenario.hpp"
#include "bsw/simulator.hpp"

using namespace bsw;

namespace {

Quat random_quat(SplitMix64& r, double max_angle) {
  Vec3 axis(r.normal(), r.normal(), r.normal());
  return Quat(Eigen::AngleAxisd(r.uniform(0.0, max_angle), axis.normalized()));
}
Vec3 random_vec(SplitMix64& r) { return {r.normal(), r.normal(), r.normal()}; }

/// The square of Section 4 with leaders starting exactly on their reference.
std::string theorem1_square(const std::string& schedule) {
  return R"(
format_version: 1
name: theorem1
seed: 5
duration: 40
rates: {control_hz: 1000, log_hz: 10}
gains: {formation: {kp: 0.5, kv: 2.0}, attitude: {kq: 1.0, kw: 10.0}}
defaults: {mass: 0.8, inertia: [[1, 0.1, 0.1], [0.1, 0.1, 0.1], [0.1, 0.1, 0.9]], initial: {position_spread: 2.0}}
agents:
  - {id: 1, role: leader, target: [0, 0, 0], initial: {position: [0, 0, 0], velocity: [0.5, 0, 0]}}
  - {id: 2, role: leader, target: [1, 0, 0], initial: {position: [1, 0, 0], velocity: [0.5, 0, 0]}}
  - {id: 3, role: follower}
  - {id: 4, role: follower}
adjacency: {complete: 1.0}
bearings:
  - {from: 1, to: 2, g: [1, 0, 0]}
  - {from: 1, to: 3, g: [0, 0, 1]}
  - {from: 1, to: 4, g: [0.7071067811865476, 0, 0.7071067811865476]}
  - {from: 2, to: 3, g: [-0.7071067811865476, 0, 0.7071067811865476]}
  - {from: 2, to: 4, g: [0, 0, 1]}
  - {from: 3, to: 4, g: [1, 0, 0]}
schedule:
  base_velocity: [0.5, 0, 0]
  phases:
)" + schedule;
}

double max_follower_error(const Scenario& s, const Simulation& sim) {
  const FormationState f = evaluate(s.schedule, sim.time());
  double e = 0.0;
  for (size_t i = 0; i < s.agents.size(); ++i) {
    if (s.agents[i].role == Role::leader) continue;
    const Vec3 target = f.origin + f.scale * (f.orientation() * leader_offset_F(s, static_cast<int>(i)));
    e = std::max(e, (sim.states()[i].p_W - target).norm());
  }
  return e;
}

}  // namespace

TEST_CASE("Law (22) in the formation frame equals the world-frame law for tilted agents", "[control]") {
  // Every agent has the same heading psi but its own tilt; F_i = Rz(psi) for all. The step's
  // output, rotated to W, must be (22) evaluated directly in W with g* rotated by Rz(psi).
  SplitMix64 r(31);
  for (int trial = 0; trial < 200; ++trial) {
    const double psi = r.uniform(-3.0, 3.0);
    const Quat q_WF = yaw_quat(psi);
    const int m = 3;
    RigidBodyState self;
    self.p_W = random_vec(r);
    self.v_W = random_vec(r);
    self.q_WB = q_WF * Quat(Eigen::AngleAxisd(r.uniform(0, 0.5), Vec3(r.normal(), r.normal(), 0).normalized()));
    std::vector<Vec3> g_star{Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0.6, 0, 0.8)};
    const ControllerParams p = make_params(Role::follower, Mat3::Identity(), {0.5, 2.0, 1.0}, {}, {}, g_star, {1, 1, 1});
    std::vector<NeighborInput> in(m);
    Vec3 sum_W = Vec3::Zero();
    Mat3 xi_W = Mat3::Zero();
    for (int k = 0; k < m; ++k) {
      RigidBodyState other;
      other.p_W = self.p_W + random_vec(r);
      other.v_W = random_vec(r);
      other.q_WB = q_WF * Quat(Eigen::AngleAxisd(r.uniform(0, 0.5), Vec3(r.normal(), r.normal(), 0).normalized()));
      const Vec3 a_W = random_vec(r);
      in[static_cast<size_t>(k)].meas = sense(self, other);
      in[static_cast<size_t>(k)].msg = NeighborBroadcast{other.omega_B, other.q_WB.conjugate() * a_W};
      const Mat3 P_W = projection(q_WF * g_star[static_cast<size_t>(k)]);
      sum_W += P_W * (0.5 * (self.p_W - other.p_W) + 2.0 * (self.v_W - other.v_W) - a_W);
      xi_W += P_W;
    }
    ControllerInputs ci;
    ci.own = {self.q_WB, Vec3::Zero()};
    ci.neighbors = &in;
    const ControllerOutput out = step(p, ci);
    const Vec3 expected_W = -(xi_W.inverse() * sum_W);
    REQUIRE((q_WF * out.accel_torque().accel_F - expected_W).norm() < 1e-12 * std::max(1.0, expected_W.norm()));
    REQUIRE(out.status == StepStatus::ok);
    // The same inputs give the same output, bit for bit.
    const ControllerOutput again = step(p, ci);
    REQUIRE(again.accel_torque().accel_F == out.accel_torque().accel_F);
    REQUIRE(again.accel_torque().torque_B == out.accel_torque().torque_B);
  }
}

TEST_CASE("Missing neighbours: (22) over the rest, or hold when their bearings are collinear", "[control]") {
  const std::vector<Vec3> g_star{Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(-1, 0, 0)};
  const ControllerParams p = make_params(Role::follower, Mat3::Identity(), {}, {}, {}, g_star, {1, 1, 1});
  std::vector<NeighborInput> in(3);
  for (size_t k = 0; k < 3; ++k) in[k].meas.bearing_B = g_star[k];
  ControllerInputs ci;
  ci.neighbors = &in;
  CHECK(step(p, ci).status == StepStatus::ok);
  in[0].valid = false;
  CHECK(step(p, ci).status == StepStatus::degraded);
  in[0].valid = true;
  in[1].valid = false;  // +x and -x remain: collinear, xi singular (Lemma 1)
  const ControllerOutput out = step(p, ci);
  CHECK(out.status == StepStatus::hold);
  CHECK(out.accel_torque().accel_F == Vec3::Zero());
  CHECK_THROWS_AS(make_params(Role::follower, Mat3::Identity(), {}, {}, {}, {Vec3(1, 0, 0), Vec3(-1, 0, 0)}, {1, 1}),
                  std::invalid_argument);
}

TEST_CASE("Theorem 1: follower errors decay at the slow root of s^2 + k_v s + k_p", "[control][theorem1]") {
  // GIVEN the square with leaders on their (moving) reference and followers up to 2 m off
  const Scenario s = parse_scenario(theorem1_square("    - {name: hold, t_start: 0}\n"), "theorem1.yaml");
  Simulation sim(s);
  // WHEN it runs, THEN log|delta| falls with slope (-k_v + sqrt(k_v^2 - 4 k_p)) / 2 = -0.2929
  const double slow = (-2.0 + std::sqrt(4.0 - 2.0)) / 2.0;
  double e10 = 0.0, e30 = 0.0;
  while (sim.time() < 30.0 - 1e-9) {
    sim.step();
    if (sim.tick() == 10000) e10 = max_follower_error(s, sim);
  }
  e30 = max_follower_error(s, sim);
  const double rate = std::log(e30 / e10) / 20.0;
  INFO("measured rate " << rate << " 1/s, expected " << slow);
  CHECK(rate == Approx(slow).epsilon(0.01));
  CHECK(e30 < 1e-3);
}

TEST_CASE("Theorem 2: synchronization alone makes attitudes and rates agree, V never increases", "[control][theorem2]") {
  // GIVEN 5 heterogeneous rigid bodies on a weighted ring with chords, random attitudes and rates,
  // driven only by (34) (no leader tracking)
  SplitMix64 r(41);
  const int n = 5;
  const std::vector<Edge> edges{{0, 1, 1.0}, {1, 2, 0.5}, {2, 3, 2.0}, {3, 4, 1.0}, {0, 4, 1.5}, {0, 2, 0.7}};
  const Graph g(n, edges);
  const AttitudeGains gains{1.0, 10.0};
  std::vector<RigidBodyState> x(n);
  std::vector<Mat3> J(n);
  std::vector<DoubleIntegratorAirframe> models;
  for (int i = 0; i < n; ++i) {
    const Eigen::Matrix3d a = Eigen::Matrix3d::Random() * 0.05;
    J[static_cast<size_t>(i)] = Vec3(0.01 + 0.01 * i, 0.02, 0.03).asDiagonal().toDenseMatrix() + a * a.transpose();
    models.emplace_back(AirframeParams{1.0, J[static_cast<size_t>(i)]});
    x[static_cast<size_t>(i)].q_WB = random_quat(r, 2.5);
    x[static_cast<size_t>(i)].omega_B = 0.5 * random_vec(r);
  }
  const auto lyapunov = [&] {
    double v = 0.0;
    for (int i = 0; i < n; ++i) {
      for (const auto& nb : g.neighbors(i)) {
        const Quat qij = relative_attitude(x[static_cast<size_t>(i)].q_WB, x[static_cast<size_t>(nb.index)].q_WB);
        v += 0.5 * nb.weight * gains.kq * (2.0 - 2.0 * qij.w());  // |Q_ij - Q_I|^2 = 2 - 2 eta
      }
      v += 0.5 * x[static_cast<size_t>(i)].omega_B.squaredNorm();
    }
    return v;
  };
  const double h = 1e-3;
  const double v0 = lyapunov();
  Vec3 sum0 = Vec3::Zero();
  for (const auto& xi : x) sum0 += xi.omega_B;
  double v = v0, worst_increase = 0.0;
  // WHEN it runs for 400 s at 1 kHz
  for (int k = 0; k < 400000; ++k) {
    for (int i = 0; i < n; ++i) {
      ControllerParams p;
      p.sync = gains;
      std::vector<NeighborInput> in;
      for (const auto& nb : g.neighbors(i)) {
        NeighborInput ni;
        ni.meas = sense(x[static_cast<size_t>(i)], x[static_cast<size_t>(nb.index)]);
        ni.msg.omega_B = x[static_cast<size_t>(nb.index)].omega_B;
        in.push_back(ni);
        p.weight.push_back(nb.weight);
      }
      const Vec3 wdot = sync_angular_accel(p, {x[static_cast<size_t>(i)].q_WB, x[static_cast<size_t>(i)].omega_B}, in);
      models[static_cast<size_t>(i)].hold(x[static_cast<size_t>(i)], AccelerationTorque{Vec3::Zero(), torque_for(J[static_cast<size_t>(i)], x[static_cast<size_t>(i)].omega_B, wdot)});
    }
    for (int i = 0; i < n; ++i) models[static_cast<size_t>(i)].integrate(x[static_cast<size_t>(i)], h);
    const double next = lyapunov();
    worst_increase = std::max(worst_increase, next - v);
    v = next;
  }
  // THEN V is non-increasing (up to the zero-order hold of the gyroscopic term); (34) conserves
  // the sum of the body rates, so V tends to 1/2 n |mean omega|^2, its value at synchronization
  Vec3 sum_end = Vec3::Zero();
  for (const auto& xi : x) sum_end += xi.omega_B;
  const double v_sync = 0.5 * sum_end.squaredNorm() / n;
  INFO("V(0) = " << v0 << ", V(end) = " << v << ", V at synchronization " << v_sync
                 << ", worst single-step increase " << worst_increase);
  CHECK(worst_increase < 1e-9 * v0);
  // Conserved exactly in continuous time; the hold of S(omega) J omega over a period drifts it.
  CHECK((sum_end - sum0).norm() < 1e-3 * sum0.norm());
  CHECK(std::abs(v - v_sync) < 1e-9 * v0);
  for (const Edge& e : edges) {
    const Quat qij = relative_attitude(x[static_cast<size_t>(e.i)].q_WB, x[static_cast<size_t>(e.j)].q_WB);
    CHECK(qij.vec().norm() < 1e-3);
    CHECK((x[static_cast<size_t>(e.i)].omega_B - x[static_cast<size_t>(e.j)].omega_B).norm() < 1e-4);
  }
}

TEST_CASE("Leader attitude tracking follows a turning Q_d(t) with omega_d feed-forward", "[control]") {
  // A leader alone tracks a heading ramp of 0.1 rad/s about z from a 40 degree initial error.
  SplitMix64 r(51);
  AirframeParams af{0.8, (Mat3() << 1.0, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.9).finished()};
  DoubleIntegratorAirframe model(af);
  RigidBodyState x;
  x.q_WB = random_quat(r, 0.7);
  const AttitudeGains g{1.0, 10.0};
  const double h = 1e-3, rate = 0.1;
  double err = 0.0;
  for (int k = 0; k <= 300000; ++k) {
    const double t = k * h;
    LeaderReference ref;
    ref.q_WD = yaw_quat(rate * t);
    ref.omega_D = Vec3(0, 0, rate);
    err = relative_attitude(x.q_WB, ref.q_WD).vec().norm();
    const Vec3 wdot = tracking_angular_accel(g, {x.q_WB, x.omega_B}, ref);
    model.hold(x, AccelerationTorque{Vec3::Zero(), torque_for(af.inertia, x.omega_B, wdot)});
    model.integrate(x, h);
  }
  CHECK(err < 1e-5);
  CHECK((x.omega_B - Vec3(0, 0, rate)).norm() < 1e-5);
}

TEST_CASE("The double integrator airframe integrates torque-free rotation conserving energy and momentum", "[dynamics]") {
  AirframeParams af{1.0, Vec3(0.02, 0.03, 0.05).asDiagonal().toDenseMatrix()};
  DoubleIntegratorAirframe model(af);
  RigidBodyState x;
  model.hold(x, AccelerationTorque{Vec3(0, 0, 1), Vec3::Zero()});  // +z is unchanged by any heading
  x.omega_B = Vec3(0.3, 2.0, 0.1);  // near the unstable intermediate axis: a demanding case
  const auto energy = [&] { return 0.5 * x.omega_B.dot(af.inertia * x.omega_B); };
  const auto momentum_W = [&] { return Vec3(x.q_WB * (af.inertia * x.omega_B)); };
  const double e0 = energy();
  const Vec3 l0 = momentum_W();
  for (int k = 0; k < 20000; ++k) {
    model.integrate(x, 1e-3);
    REQUIRE(std::abs(x.q_WB.norm() - 1.0) < 1e-15);
  }
  CHECK(std::abs(energy() - e0) < 1e-8 * e0);
  CHECK((momentum_W() - l0).norm() < 1e-8 * l0.norm());
  // The held world acceleration integrates exactly: p = a t^2 / 2 after 20 s.
  CHECK(std::abs(x.p_W.z() - 200.0) < 1e-9);
  CHECK(std::abs(x.v_W.z() - 20.0) < 1e-9);
}

TEST_CASE("extrapolate moves a state by its velocity and body rate", "[dynamics]") {
  RigidBodyState x;
  x.p_W = Vec3(1, 2, 3);
  x.v_W = Vec3(0.5, 0, -1);
  x.omega_B = Vec3(0, 0, 0.2);
  const RigidBodyState y = extrapolate(x, 0.5);
  CHECK((y.p_W - Vec3(1.25, 2, 2.5)).norm() < 1e-15);
  CHECK(std::abs(yaw_of(y.q_WB) - 0.1) < 1e-12);
  CHECK(y.v_W == x.v_W);
  const RigidBodyState z = extrapolate(x, 0.0);
  CHECK(z.p_W == x.p_W);
  CHECK(z.q_WB.coeffs() == x.q_WB.coeffs());
}

TEST_CASE("A frozen reference keeps the pose and is at rest", "[reference]") {
  Schedule sch;
  sch.base_velocity_W = Vec3(0.5, 0, 0);
  Phase turn;
  turn.name = "turn";
  turn.heading = Maneuver{1.0, 10.0};
  turn.t_end = 20.0;
  sch.phases.push_back(turn);
  const LeaderReference r = leader_reference(evaluate(sch, 5.0), Vec3(1, 0, 0));
  const LeaderReference z = frozen(r);
  CHECK(r.v_W.norm() > 0.4);
  CHECK(r.omega_D.norm() > 0.0);
  CHECK(z.p_W == r.p_W);
  CHECK(z.q_WD.coeffs() == r.q_WD.coeffs());
  CHECK(z.v_W == Vec3::Zero());
  CHECK(z.a_W == Vec3::Zero());
  CHECK(z.omega_D == Vec3::Zero());
  CHECK(z.domega_D == Vec3::Zero());
}
