// The control laws: frames, Theorem 1's rate, Theorem 2's Lyapunov function, leader tracking.
#include <catch2/catch.hpp>

#include <cmath>

#include <Eigen/Eigenvalues>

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

// Draws are sequenced one per statement (or in a braced list): the order in which a function's
// arguments are evaluated is unspecified, and gcc and clang must test the same inputs.
Quat random_quat(SplitMix64& r, double max_angle) {
  const double x = r.normal(), y = r.normal(), z = r.normal();
  const double angle = r.uniform(0.0, max_angle);
  return Quat(Eigen::AngleAxisd(angle, Vec3(x, y, z).normalized()));
}
/// The rotation Exp(phi) of a rotation vector, written independently of the code under test.
Quat exp_quat(const Vec3& phi) {
  const double angle = phi.norm();
  if (angle == 0.0) return Quat::Identity();
  const Vec3 v = std::sin(0.5 * angle) * phi / angle;
  return {std::cos(0.5 * angle), v.x(), v.y(), v.z()};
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

/// The square flown from 0 to `until` (its duration when negative): the largest bearing error at
/// every 10th tick from `from` s on (a NaN kept), and every agent's state at the end.
struct Flown {
  double worst = 0.0;
  std::vector<RigidBodyState> end;
};
Flown fly_worst(const Scenario& sc, double from, double until = -1.0) {
  Simulation sim(sc);
  Flown f;
  const double stop = until < 0.0 ? sc.duration_s : until;
  while (sim.time() < stop - 1e-9) {
    sim.step();
    if (sim.time() >= from && sim.tick() % 10 == 0) {
      for (const EdgeError& e : sim.errors()) f.worst = max_keep_nan(f.worst, e.bearing);
    }
  }
  f.end = sim.states();
  return f;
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
    {
      const double angle = r.uniform(0, 0.5), ux = r.normal(), uy = r.normal();
      self.q_WB = q_WF * Quat(Eigen::AngleAxisd(angle, Vec3(ux, uy, 0).normalized()));
    }
    std::vector<Vec3> g_star{Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0.6, 0, 0.8)};
    const ControllerParams p = make_params(Role::follower, Mat3::Identity(), {0.5, 2.0, 1.0}, {}, {}, g_star, {1, 1, 1});
    std::vector<NeighborInput> in(m);
    Vec3 sum_W = Vec3::Zero();
    Mat3 xi_W = Mat3::Zero();
    for (int k = 0; k < m; ++k) {
      RigidBodyState other;
      other.p_W = self.p_W + random_vec(r);
      other.v_W = random_vec(r);
      {
        const double angle = r.uniform(0, 0.5), ux = r.normal(), uy = r.normal();
        other.q_WB = q_WF * Quat(Eigen::AngleAxisd(angle, Vec3(ux, uy, 0).normalized()));
      }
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

TEST_CASE("Missing neighbours: (22) and (34) over the rest with xi_i recomputed or the hold when their bearings are collinear", "[control]") {
  // GIVEN a follower with four neighbours whose desired bearings are +x, +y, -x, +z (in F), every
  // agent tilted and turned to a common heading psi, and nonzero relative positions, velocities,
  // accelerations, attitudes and rates for every neighbour, including the ones marked missing
  // (their last, stale sample must be ignored, not used).
  SplitMix64 r(37);
  const std::vector<Vec3> g_star{Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(-1, 0, 0), Vec3(0, 0, 1)};
  const std::vector<double> a{1.0, 0.5, 2.0, 1.5};
  const FormationGains fg{0.5, 2.0, 1.0};
  const AttitudeGains sync{1.0, 10.0};
  const ControllerParams p = make_params(Role::follower, Mat3::Identity(), fg, sync, {}, g_star, a);
  const auto tilted = [&](const Quat& q_WF) {
    const double ux = r.normal(), uy = r.normal();
    const double angle = r.uniform(0.0, 0.5);
    return Quat(q_WF * Quat(Eigen::AngleAxisd(angle, Vec3(ux, uy, 0).normalized())));
  };
  int degraded_cases = 0, hold_cases = 0;
  // Which neighbours are present: all but z (xi = diag(1, 2, 3) in F), all but y, only y and z,
  // only +x and +y; then the collinear ones: +x and -x, only +x, none.
  const std::vector<std::vector<bool>> masks{{true, true, true, false}, {true, false, true, true},
                                             {false, true, false, true}, {true, true, false, false},
                                             {true, false, true, false}, {true, false, false, false},
                                             {false, false, false, false}};
  for (int trial = 0; trial < 50; ++trial) {
    const Quat q_WF = yaw_quat(r.uniform(-3.0, 3.0));
    RigidBodyState self;
    self.p_W = random_vec(r);
    self.v_W = random_vec(r);
    self.q_WB = tilted(q_WF);
    self.omega_B = random_vec(r);
    std::vector<NeighborInput> in(4);
    std::vector<RigidBodyState> other(4);
    std::vector<Vec3> a_W(4);
    for (size_t k = 0; k < 4; ++k) {
      other[k].p_W = self.p_W + random_vec(r);
      other[k].v_W = random_vec(r);
      other[k].q_WB = tilted(q_WF);
      other[k].omega_B = random_vec(r);
      a_W[k] = random_vec(r);
      in[k].meas = sense(self, other[k]);
      in[k].msg = NeighborBroadcast{other[k].omega_B, other[k].q_WB.conjugate() * a_W[k]};
    }
    for (const auto& mask : masks) {
      for (size_t k = 0; k < 4; ++k) in[k].valid = mask[k];
      // Expected, written in W over the present neighbours only: xi_i and the sum both.
      Vec3 sum_W = Vec3::Zero(), sync_B = Vec3::Zero();
      Mat3 xi_W = Mat3::Zero(), xi_all_W = Mat3::Zero();
      for (size_t k = 0; k < 4; ++k) {
        const Mat3 P_W = projection(q_WF * g_star[k]);
        xi_all_W += P_W;
        if (!mask[k]) continue;
        sum_W += P_W * (fg.kp * (self.p_W - other[k].p_W) + fg.kv * (self.v_W - other[k].v_W) - a_W[k]);
        xi_W += P_W;
        sync_B -= a[k] * (sync.kq * relative_attitude(self.q_WB, other[k].q_WB).vec() +
                          sync.kw * (self.omega_B - other[k].omega_B));
      }
      ControllerInputs ci;
      ci.own = {self.q_WB, self.omega_B, self.v_W};
      ci.neighbors = &in;
      ci.hold = HoldMode::safe;
      const ControllerOutput out = step(p, ci);
      INFO("trial " << trial << ", present " << mask[0] << mask[1] << mask[2] << mask[3]);
      // (34) always runs over the present neighbours, whatever (22) does.
      CHECK((out.angular_accel_B - sync_B).norm() < 1e-12 * std::max(1.0, sync_B.norm()));
      const Eigen::SelfAdjointEigenSolver<Mat3> es(xi_W, Eigen::EigenvaluesOnly);
      if (es.eigenvalues()(0) > 0.5) {
        // THEN (22) over the rest, with xi_i over the rest (Lemma 1), and the status says so
        const Vec3 expected_W = -(xi_W.inverse() * sum_W);
        CHECK(out.status == StepStatus::degraded);
        CHECK((q_WF * out.accel_torque().accel_F - expected_W).norm() < 1e-12 * std::max(1.0, expected_W.norm()));
        // (the full xi_i^-1 would give another answer: the case discriminates)
        CHECK((xi_all_W.inverse() * sum_W + expected_W).norm() > 1e-2);
        ++degraded_cases;
      } else {
        // THEN with collinear (or no) bearings xi_i is singular, and the follower holds: (22)
        // with the pseudo-inverse where the bearings left see, and in their null space the mean
        // of k_v (v_j - v_i) + v_dot_j over the neighbours left; with none, -k_v v_i
        CHECK(es.eigenvalues()(0) < 1e-12);
        CHECK(out.status == StepStatus::hold);
        const Eigen::SelfAdjointEigenSolver<Mat3> full(xi_W);
        Mat3 pinv_W = Mat3::Zero(), null_W = Mat3::Zero();
        for (int e = 0; e < 3; ++e) {
          const Vec3 v = full.eigenvectors().col(e);
          if (full.eigenvalues()(e) < 1e-9) {
            null_W += v * v.transpose();
          } else {
            pinv_W += v * v.transpose() / full.eigenvalues()(e);
          }
        }
        Vec3 match_W = Vec3::Zero();
        int left = 0;
        for (size_t k = 0; k < 4; ++k) {
          if (!mask[k]) continue;
          match_W += fg.kv * (other[k].v_W - self.v_W) + fg.accel_feedforward * a_W[k];
          ++left;
        }
        const Vec3 expected_W = left == 0 ? Vec3(-fg.kv * self.v_W) : Vec3(-(pinv_W * sum_W) + null_W * match_W / left);
        CHECK((q_WF * out.accel_torque().accel_F - expected_W).norm() < 1e-9 * std::max(1.0, expected_W.norm()));
        CHECK(std::isfinite(out.accel_torque().accel_F.norm()));
        // (a short gap coasts: no translational command, (34) as before)
        ci.hold = HoldMode::coast;
        const ControllerOutput coast = step(p, ci);
        CHECK(coast.status == StepStatus::hold);
        CHECK(coast.accel_torque().accel_F == Vec3::Zero());
        CHECK(coast.angular_accel_B == out.angular_accel_B);
        // (the plain pseudo-inverse would give another answer: the velocity matching acts)
        CHECK((pinv_W * sum_W + expected_W).norm() > 1e-3);
        ++hold_cases;
      }
    }
    for (auto& n : in) n.valid = true;
    ControllerInputs ci;
    ci.own = {self.q_WB, self.omega_B, self.v_W};
    ci.neighbors = &in;
    CHECK(step(p, ci).status == StepStatus::ok);
  }
  CHECK(degraded_cases == 50 * 4);
  CHECK(hold_cases == 50 * 3);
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

TEST_CASE("Theorem 2: synchronization alone makes attitudes and rates agree and V never increases", "[control][theorem2]") {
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
    models.emplace_back(AirframeParams{1.0, J[static_cast<size_t>(i)], {}});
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
  AirframeParams af{0.8, (Mat3() << 1.0, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.9).finished(), {}};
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

TEST_CASE("Leader attitude tracking: the commanded omega_dot gives omega~_dot = -k_q q~ - k_omega omega~ for any omega_d(t)", "[control][tracking]") {
  // GIVEN random attitudes Q_i, Q_d, rates omega_i, omega_d (any axis) and a random omega_d_dot.
  // Along Q_i(t) = Q_i (x) Exp(omega_i t), omega_i(t) = omega_i + u t with u the law's output, and
  // Q_d(t) = Q_d (x) Exp(omega_d t), omega_d(t) = omega_d + omega_d_dot t, the error
  // omega~(t) = omega_i(t) - R(Q~(t)) omega_d(t) of (32) must have, at t = 0, the derivative
  // -k_q q~ - k_omega omega~. Without the R(Q~) omega_d_dot term, or the omega~ x R(Q~) omega_d
  // term, the derivative is off by that term, of order one for these inputs.
  // Central differences with h = 1e-5: truncation h^2/6 |d3 omega~/dt3|, which is below about
  // (|omega_i| + |omega_d|)^3 (|omega_d| + |omega_d_dot|) < 1e3 for these magnitudes, i.e. < 2e-8;
  // rounding eps |omega~| / h < 1e-10. The tolerance is 1e-7.
  SplitMix64 r(53);
  const AttitudeGains g{1.3, 4.0};
  const double h = 1e-5;
  double worst = 0.0, worst_q = 0.0, smallest_ff = 1e9;
  for (int trial = 0; trial < 500; ++trial) {
    const Quat q0 = random_quat(r, 3.0), qd0 = random_quat(r, 3.0);
    const Vec3 w0 = random_vec(r), wd0 = random_vec(r), wd_dot = random_vec(r);
    LeaderReference ref;
    ref.q_WD = qd0;
    ref.omega_D = wd0;
    ref.domega_D = wd_dot;
    const Vec3 u = tracking_angular_accel(g, {q0, w0}, ref);
    const auto q_err_at = [&](double t) {
      return Quat(exp_quat(wd0 * t).conjugate() * qd0.conjugate() * q0 * exp_quat(w0 * t));
    };
    const auto omega_err_at = [&](double t) {
      return Vec3((w0 + t * u) - paper_R(q_err_at(t)) * (wd0 + t * wd_dot));
    };
    const Quat q_err = relative_attitude(q0, qd0);
    const Vec3 omega_err = omega_err_at(0.0);
    const Vec3 fd = (omega_err_at(h) - omega_err_at(-h)) / (2.0 * h);
    const Vec3 expected = -g.kq * q_err.vec() - g.kw * omega_err;
    worst = std::max(worst, (fd - expected).norm());
    REQUIRE((fd - expected).norm() < 1e-7);
    // And omega~ is the body rate of Q~: d/dt Q~ = 1/2 Q~ (x) (omega~, 0), so (32)-(33) agree with
    // the code's frames.
    const Eigen::Vector4d dq = (q_err_at(h).coeffs() - q_err_at(-h).coeffs()) / (2.0 * h);
    worst_q = std::max(worst_q, (dq - quat_derivative_coeffs(q_err_at(0.0), omega_err)).norm());
    REQUIRE((dq - quat_derivative_coeffs(q_err_at(0.0), omega_err)).norm() < 1e-7);
    // Both feed-forward terms are far above the tolerance in every trial.
    const Vec3 wd_B = paper_R(q_err) * wd0;
    smallest_ff = std::min({smallest_ff, (paper_R(q_err) * wd_dot).norm(), omega_err.cross(wd_B).norm()});
  }
  INFO("worst |fd - expected| " << worst << ", quaternion " << worst_q << ", smallest feed-forward term " << smallest_ff);
  CHECK(worst < 1e-7);
  CHECK(smallest_ff > 1e-4);
}

TEST_CASE("Leader attitude tracking of a Q_d(t) with a time-varying omega_d(t) follows the error dynamics and converges", "[control][tracking]") {
  // GIVEN a desired attitude turning about a moving axis, omega_d(t) = (0.4 sin 0.9t, 0.3 cos 0.5t,
  // 0.2 + 0.3 sin 0.7t) rad/s in D (so omega_d_dot != 0 and omega_d is not along a fixed axis),
  // and a leader starting 2 rad off with a 1 rad/s rate error. The closed loop Q_i' = 1/2 Q_i (x)
  // omega_i, omega_i' = u(Q_i, omega_i, Q_d, omega_d, omega_d_dot) is integrated together with
  // Q_d' = 1/2 Q_d (x) omega_d by RK4 at h = 1 ms (the law is evaluated at every stage: this
  // tests the law, not the zero-order hold), and so is the error system alone:
  // Q~' = 1/2 Q~ (x) omega~, omega~' = -k_q q~ - k_omega omega~.
  // THEN the two agree along the way (two RK4 integrations of one continuous system in different
  // coordinates: they differ by RK4's global error, ~h^4, seen at 1e-13), and the tracking
  // error vanishes. Without the R(Q~) omega_d_dot term the error stays near |omega_d_dot| / k_q;
  // without the omega~ x R(Q~) omega_d term it still converges (that term does no work on
  // V = 2 k_q (1 - eta~) + |omega~|^2 / 2) but along another path, which the comparison catches.
  // Gains with a slow linearised root of s^2 + k_omega s + k_q / 2 at -0.38 1/s.
  const AttitudeGains g{2.0, 3.0};
  const auto omega_d = [](double t) {
    return Vec3(0.4 * std::sin(0.9 * t), 0.3 * std::cos(0.5 * t), 0.2 + 0.3 * std::sin(0.7 * t));
  };
  const auto omega_d_dot = [](double t) {
    return Vec3(0.36 * std::cos(0.9 * t), -0.15 * std::sin(0.5 * t), 0.21 * std::cos(0.7 * t));
  };
  using V4 = Eigen::Vector4d;
  struct X {  // the leader and its reference
    V4 q, qd;
    Vec3 w;
  };
  struct E {  // the error system alone
    V4 qe;
    Vec3 we;
  };
  const auto fx = [&](double t, const X& x) {
    const Quat q(x.q / x.q.norm()), qd(x.qd / x.qd.norm());
    LeaderReference ref;
    ref.q_WD = qd;
    ref.omega_D = omega_d(t);
    ref.domega_D = omega_d_dot(t);
    return X{quat_derivative_coeffs(q, x.w), quat_derivative_coeffs(qd, omega_d(t)),
             tracking_angular_accel(g, {q, x.w}, ref)};
  };
  const auto fe = [&](const E& e) {
    const Quat qe(e.qe / e.qe.norm());
    return E{quat_derivative_coeffs(qe, e.we), -g.kq * canonical(qe).vec() - g.kw * e.we};
  };
  const Quat q0(Eigen::AngleAxisd(2.0, Vec3(1, -2, 0.5).normalized()));
  const Quat qd0(Eigen::AngleAxisd(0.7, Vec3(0.3, 1, -0.2).normalized()));
  X x{q0.coeffs(), qd0.coeffs(), Vec3::Zero()};
  E e{(qd0.conjugate() * q0).coeffs(), Vec3::Zero()};
  x.w = paper_R(Quat(e.qe)) * omega_d(0.0) + Vec3(0.6, -0.5, 0.6);
  e.we = x.w - paper_R(Quat(e.qe)) * omega_d(0.0);
  const double h = 1e-3;
  double worst_q = 0.0, worst_w = 0.0, err_early = 0.0;
  for (int k = 0; k < 60000; ++k) {
    const double t = k * h;
    const X k1 = fx(t, x);
    const X k2 = fx(t + h / 2, {x.q + h / 2 * k1.q, x.qd + h / 2 * k1.qd, x.w + h / 2 * k1.w});
    const X k3 = fx(t + h / 2, {x.q + h / 2 * k2.q, x.qd + h / 2 * k2.qd, x.w + h / 2 * k2.w});
    const X k4 = fx(t + h, {x.q + h * k3.q, x.qd + h * k3.qd, x.w + h * k3.w});
    x.q += h / 6 * (k1.q + 2 * k2.q + 2 * k3.q + k4.q);
    x.qd += h / 6 * (k1.qd + 2 * k2.qd + 2 * k3.qd + k4.qd);
    x.w += h / 6 * (k1.w + 2 * k2.w + 2 * k3.w + k4.w);
    x.q.normalize();
    x.qd.normalize();
    const E m1 = fe(e);
    const E m2 = fe({e.qe + h / 2 * m1.qe, e.we + h / 2 * m1.we});
    const E m3 = fe({e.qe + h / 2 * m2.qe, e.we + h / 2 * m2.we});
    const E m4 = fe({e.qe + h * m3.qe, e.we + h * m3.we});
    e.qe += h / 6 * (m1.qe + 2 * m2.qe + 2 * m3.qe + m4.qe);
    e.we += h / 6 * (m1.we + 2 * m2.we + 2 * m3.we + m4.we);
    e.qe.normalize();
    // The simulated error against the predicted one over the transient (the first 20 s).
    if (k < 20000) {
      const Quat q_err = canonical(Quat(x.qd).conjugate() * Quat(x.q));
      const Vec3 w_err = x.w - paper_R(q_err) * omega_d(t + h);
      worst_q = std::max(worst_q, (q_err.coeffs() - canonical(Quat(e.qe)).coeffs()).norm());
      worst_w = std::max(worst_w, (w_err - e.we).norm());
      if (k == 1999) err_early = q_err.vec().norm();
    }
  }
  const Quat q_err_end = relative_attitude(Quat(x.q), Quat(x.qd));
  const Vec3 w_err_end = x.w - paper_R(q_err_end) * omega_d(60.0);
  INFO("worst deviation from the error dynamics over 20 s: quaternion " << worst_q << ", rate " << worst_w
       << "; tracking error |q~| at 2 s " << err_early << ", at 60 s " << q_err_end.vec().norm());
  CHECK(worst_q < 1e-9);
  CHECK(worst_w < 1e-9);
  CHECK(err_early > 0.1);  // a real transient was compared
  CHECK(q_err_end.vec().norm() < 1e-6);
  CHECK(w_err_end.norm() < 1e-6);
}

TEST_CASE("The paper model integrates torque-free rotation conserving energy and momentum", "[dynamics]") {
  AirframeParams af{1.0, Vec3(0.02, 0.03, 0.05).asDiagonal().toDenseMatrix(), {}};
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

TEST_CASE("A leader with missing neighbours says degraded and still tracks its reference", "[control]") {
  // GIVEN a leader with two neighbours and a reference 1 m ahead
  const ControllerParams p = make_params(Role::leader, Mat3::Identity(), {0.5, 2.0, 1.0}, {1.0, 10.0}, {1.0, 10.0},
                                         {Vec3(1, 0, 0), Vec3(0, 1, 0)}, {1, 1});
  std::vector<NeighborInput> in(2);
  LeaderReference ref;
  ref.p_W = Vec3(1, 0, 0);
  LeaderNavigation nav;
  ControllerInputs ci;
  ci.neighbors = &in;
  ci.reference = &ref;
  ci.navigation = &nav;
  CHECK(step(p, ci).status == StepStatus::ok);
  // WHEN one, then both, are missing
  for (const int missing : {1, 2}) {
    for (int k = 0; k < 2; ++k) in[static_cast<size_t>(k)].valid = k >= missing;
    const ControllerOutput out = step(p, ci);
    // THEN the status is degraded and the translational command is still k_p (p_ref - p)
    CHECK(out.status == StepStatus::degraded);
    CHECK((out.accel_torque().accel_F - Vec3(0.5, 0, 0)).norm() < 1e-15);
  }
}

TEST_CASE("Rotating-frame terms: a rigidly turning formation gets exactly its own acceleration and (22) does not", "[control][rotating]") {
  // A follower and three neighbours on a formation turning about the world z axis through the
  // origin at Omega = 0.3 rad/s, speeding up at 0.05 rad/s^2; level agents, heading 0 (F = W).
  const Vec3 omega(0, 0, 0.3), omega_dot(0, 0, 0.05);
  const Vec3 p_i(1.0, 0.5, 0.2);
  const std::vector<Vec3> p_j = {Vec3(2.0, 0.3, 0.0), Vec3(0.5, 1.5, 0.8), Vec3(1.2, -0.7, 1.1)};
  const auto vel = [&](const Vec3& p) { return Vec3(omega.cross(p)); };
  const auto acc = [&](const Vec3& p) { return Vec3(omega.cross(omega.cross(p)) + omega_dot.cross(p)); };
  std::vector<Vec3> g;
  std::vector<NeighborInput> nbrs;
  for (const Vec3& p : p_j) {
    g.push_back((p - p_i).normalized());
    NeighborInput nb;
    nb.meas.bearing_B = g.back();  // at its desired bearing
    nb.meas.range_m = (p - p_i).norm();
    nb.meas.rel_velocity_B = vel(p) - vel(p_i);
    nb.msg.accel_B = acc(p);
    nbrs.push_back(nb);
  }
  FormationGains gains;
  gains.rotating_frame = true;
  const ControllerParams params = make_params(Role::follower, Mat3::Identity(), gains, {}, {}, g, {1.0, 1.0, 1.0});
  OwnState own;
  own.heading_rate = omega.z();
  own.heading_accel = omega_dot.z();
  StepStatus status;
  const Vec3 u = follower_accel_F(params, own, nbrs, HoldMode::coast, &status);
  CHECK(status == StepStatus::ok);
  CHECK((u - acc(p_i)).norm() < 1e-12);
  // Law (22) as the paper writes it damps the turning relative velocity towards zero instead.
  FormationGains paper;
  const ControllerParams p22 = make_params(Role::follower, Mat3::Identity(), paper, {}, {}, g, {1.0, 1.0, 1.0});
  const Vec3 u22 = follower_accel_F(p22, own, nbrs, HoldMode::coast, &status);
  CHECK((u22 - acc(p_i)).norm() > 0.1);
  // With Omega = 0 the extension is (22), bit for bit.
  own.heading_rate = own.heading_accel = 0.0;
  CHECK(follower_accel_F(params, own, nbrs, HoldMode::coast, &status) == follower_accel_F(p22, own, nbrs, HoldMode::coast, &status));
}

TEST_CASE("Attitude feed-forward: a follower among neighbours that turn ever faster takes their angular acceleration with no synchronization error", "[control][rotating]") {
  // Three neighbours at the follower's attitude and body rate, each accelerating at alpha: (34)
  // alone asks nothing (no error), the feed-forward asks alpha itself; a neighbour whose attitude
  // differs contributes its acceleration taken into B_i.
  const Vec3 alpha(0.01, -0.02, 0.05);
  const std::vector<Vec3> g = {Vec3::UnitX(), Vec3::UnitY(), Vec3(0.0, 0.6, 0.8)};
  std::vector<NeighborInput> nbrs(3);
  for (NeighborInput& nb : nbrs) {
    nb.msg.omega_B = Vec3(0.0, 0.0, 0.3);
    nb.omega_dot_B = alpha;
    nb.has_omega_dot = true;
  }
  AttitudeGains paper, ff;
  ff.accel_feedforward = 1.0;
  const ControllerParams p34 = make_params(Role::follower, Mat3::Identity(), {}, paper, {}, g, {1.0, 2.0, 1.0});
  const ControllerParams pff = make_params(Role::follower, Mat3::Identity(), {}, ff, {}, g, {1.0, 2.0, 1.0});
  const ControllerParams leader = make_params(Role::leader, Mat3::Identity(), {}, ff, {}, g, {1.0, 2.0, 1.0});
  const OwnState own{Quat::Identity(), Vec3(0.0, 0.0, 0.3)};
  CHECK(sync_angular_accel(p34, own, nbrs).norm() == 0.0);
  CHECK((sync_angular_accel(pff, own, nbrs) - alpha).norm() < 1e-15);
  CHECK(sync_angular_accel(leader, own, nbrs).norm() == 0.0);  // a leader's tracking has the turn's own
  // The heading form (quadrotor): the heading component of the same.
  CHECK(heading_sync_accel(p34, own, nbrs) == 0.0);
  CHECK(heading_sync_accel(pff, own, nbrs) == Approx(alpha.z()).epsilon(1e-14));
  // Neighbour 2 (weight 2) rotated by 0.4 rad about x relative to i: its acceleration enters as
  // R(Q_ij) alpha_j, weighted; the (34) part is unchanged by the feed-forward.
  nbrs[1].meas.q_ij = Quat(Eigen::AngleAxisd(0.4, Vec3::UnitX()));
  const Vec3 expected = (alpha + 2.0 * (nbrs[1].meas.q_ij.conjugate() * alpha) + alpha) / 4.0;
  CHECK((sync_angular_accel(pff, own, nbrs) - sync_angular_accel(p34, own, nbrs) - expected).norm() < 1e-15);
  // Neighbours without two broadcasts yet, or without data this step, are left out of the mean.
  nbrs[1].has_omega_dot = false;
  nbrs[2].valid = false;
  CHECK((sync_angular_accel(pff, own, nbrs) - sync_angular_accel(p34, own, nbrs) - alpha).norm() < 1e-15);
  nbrs[0].has_omega_dot = false;
  CHECK(sync_angular_accel(pff, own, nbrs) == sync_angular_accel(p34, own, nbrs));
}

TEST_CASE("Attitude feed-forward: the runtime estimates a neighbour's angular acceleration from its broadcast body rates", "[simulation][rotating]") {
  // square_attitude.yaml starts from random attitudes: every agent accelerates its rotation at
  // once. The estimate at step k + 1 is the difference of a neighbour's broadcast rates at k and
  // k + 1 over the period: its commanded omega_dot of step k, but for the gyroscopic term's change
  // within the period (RK4 integrates J omega_dot = tau - omega x J omega).
  Scenario s = load_scenario(std::string(BSW_SOURCE_DIR) + "/scenarios/square_attitude.yaml");
  s.sync.accel_feedforward = 1.0;
  Simulation sim(s);
  sim.step();
  const AgentRuntime& follower = sim.agent(2);
  REQUIRE(follower.role() == Role::follower);
  for (const NeighborInput& nb : follower.last_inputs()) CHECK_FALSE(nb.has_omega_dot);  // one broadcast so far
  for (int k = 1; k < 50; ++k) {
    std::vector<Vec3> commanded;
    for (const int j : follower.neighbors()) commanded.push_back(sim.agent(static_cast<size_t>(j)).last_output().angular_accel_B);
    sim.step();
    const auto& in = follower.last_inputs();
    for (size_t n = 0; n < in.size(); ++n) {
      INFO("step " << k << ", neighbour " << n << ": " << in[n].omega_dot_B.transpose() << " against " << commanded[n].transpose());
      REQUIRE(in[n].has_omega_dot);
      CHECK(commanded[n].norm() > 1e-3);
      CHECK((in[n].omega_dot_B - commanded[n]).norm() < 1e-2 * commanded[n].norm());
    }
  }
}

TEST_CASE("Rotating-frame terms: the square's 90 degree turn keeps its bearings within about 1e-2 against 0.37 under (22)", "[simulation][rotating]") {
  Scenario s = load_scenario(std::string(BSW_SOURCE_DIR) + "/scenarios/square.yaml");
  const auto worst_in_turn = [](const Scenario& sc) { return fly_worst(sc, 150.0, 180.0).worst; };
  const double paper = worst_in_turn(s);
  s.formation.rotating_frame = true;
  const double rotating = worst_in_turn(s);
  s.sync.accel_feedforward = 1.0;
  const double both = worst_in_turn(s);
  INFO("largest bearing error in the turn: (22) " << paper << ", with the rotating-frame terms " << rotating
       << ", and the attitude feed-forward " << both);
  CHECK(paper > 0.3);
  // Measured 1.06e-2, on the edge between the two followers at t = 163 s: what is left is the
  // followers' headings lagging the leaders' ((34) has no feed-forward of the turn).
  CHECK(rotating < 1.2e-2);
  CHECK(rotating > 5e-3);
  // With the attitude feed-forward the followers turn with their neighbours: measured 4.8e-6.
  CHECK(both < 2e-5);
  const RunSummary r = simulate(s, {});
  CHECK(r.pass());
  CHECK(r.phases[4].max_bearing_error_end < 2e-5);
}

TEST_CASE("Waypoints: the square flies a slalom through them and comes to rest at the last with its bearings within 2e-4 under both extensions", "[simulation][rotating][path]") {
  Scenario s = load_scenario(std::string(BSW_SOURCE_DIR) + "/scenarios/waypoints.yaml");
  REQUIRE(s.schedule.path.shape == Path::Shape::waypoints);
  const RunSummary r = simulate(s, {});
  CHECK(r.pass());
  // Measured 8.8e-5 at worst once under way (at 107.6 s, in the climb); 1.24e-2 without the
  // attitude feed-forward; 0.36 under (22) and (34).
  const auto [worst, end] = fly_worst(s, 40.0);
  CHECK(worst < 2e-4);
  // At rest at the last waypoint, 2 m higher, heading along the spline's last tangent.
  const auto& last = s.schedule.path.points.back();
  const Vec3 rest = s.schedule.origin_W + Vec3(last[0], last[1], -2.0);
  CHECK((end[0].p_W - rest).norm() < 1e-3);
  CHECK(end[0].v_W.norm() < 1e-4);
  CHECK(std::abs(std::remainder(yaw_of(end[0].q_WB) - evaluate(s.schedule, 240.0).heading, 2.0 * kPi)) < 1e-4);
  s.sync.accel_feedforward = 0.0;
  const double lag = fly_worst(s, 40.0).worst;
  s.formation.rotating_frame = false;
  const double paper = fly_worst(s, 40.0).worst;
  INFO("waypoints from 40 s: both extensions " << worst << ", rotating-frame terms only " << lag << ", (22) and (34) " << paper);
  CHECK(lag > 5e-3);
  CHECK(paper > 0.3);
}

TEST_CASE("Rotating-frame terms and the attitude feed-forward on the quadrotor: the square's turn within 1e-3", "[simulation][rotating][quadrotor]") {
  // The terms take the formation frame's angular acceleration from the heading acceleration the
  // cascade was asked (ControllerOutput::heading_accel), not from the whole omega_dot, whose tilt
  // part would feed the acceleration demand back on itself (it did: 1.8 from the first second).
  Scenario s = load_scenario(std::string(BSW_SOURCE_DIR) + "/scenarios/square_quadrotor.yaml");
  REQUIRE(s.dynamics == Dynamics::quadrotor);
  const double paper = fly_worst(s, 150.0).worst;
  s.formation.rotating_frame = true;
  const double rotating = fly_worst(s, 150.0).worst;
  s.sync.accel_feedforward = 1.0;
  const double both = fly_worst(s, 150.0).worst;
  INFO("largest bearing error in the turn: (22) " << paper << ", rotating-frame terms " << rotating << ", and the feed-forward " << both);
  // Measured 0.37, 1.0e-2 and 6.4e-4.
  CHECK(paper > 0.3);
  CHECK(rotating < 1.5e-2);
  CHECK(both < 1e-3);
  const RunSummary r = simulate(s, {});
  CHECK(r.pass());
  for (const PhaseResult& ph : r.phases) CHECK(ph.max_bearing_error_end < 1e-3);
}

TEST_CASE("Rotating-frame terms on curved paths: the circle and the figure eight keep their bearings where (22) lags by 0.2-0.4", "[simulation][rotating][path]") {
  Scenario c = load_scenario(std::string(BSW_SOURCE_DIR) + "/scenarios/circle.yaml");
  const RunSummary rc = simulate(c, {});
  CHECK(rc.pass());
  // Circling for good (a full turn every 126 s, the heading past 2 pi by 200 s), the formation
  // holds its shape once the scaling at 120-125 s has settled: measured 5.7e-6 from 150 s on (1.2e-5
  // before the attitude feed-forward) and 2.5e-6 at 200 s; (22) and (34) alone lag by 0.198.
  CHECK(rc.final.max_bearing_error_end < 1e-5);
  const auto [c_worst, c_end] = fly_worst(c, 150.0);
  CHECK(c_worst < 2e-5);
  const Vec3 centre = c.schedule.origin_W + 10.0 * Vec3::UnitY();
  CHECK((c_end[0].p_W - centre).norm() == Approx(10.0).epsilon(1e-4));  // leader 1 on its circle
  CHECK(std::abs(std::remainder(yaw_of(c_end[0].q_WB) - evaluate(c.schedule, 200.0).heading, 2.0 * kPi)) < 1e-4);
  c.formation.rotating_frame = false;
  c.sync.accel_feedforward = 0.0;
  const double c22 = fly_worst(c, 150.0).worst;
  INFO("circle from 150 s: rotating-frame terms " << c_worst << ", (22) " << c22);
  CHECK(c22 > 0.15);
  Scenario e = load_scenario(std::string(BSW_SOURCE_DIR) + "/scenarios/figure_eight.yaml");
  const RunSummary re = simulate(e, {});
  CHECK(re.pass());
  // Its heading rate swings between +-0.11 rad/s, its heading acceleration all the time: measured
  // 8.8e-5 at worst in flight after 60 s (at the descent); without the attitude feed-forward the
  // headings lag the leaders' and leave 1.27e-2.
  const double e_worst = fly_worst(e, 60.0).worst;
  CHECK(e_worst < 2e-4);
  e.sync.accel_feedforward = 0.0;
  const double e_lag = fly_worst(e, 60.0).worst;
  CHECK(e_lag > 5e-3);
  e.formation.rotating_frame = false;
  const double e22 = fly_worst(e, 60.0).worst;
  INFO("figure eight from 60 s: rotating-frame terms and attitude feed-forward " << e_worst << ", without the feed-forward "
       << e_lag << ", (22) " << e22);
  CHECK(e22 > 0.3);
}
