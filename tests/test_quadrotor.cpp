// The thrust-coupled quadrotor (model (6)) and its cascade: hover, steps in the desired
// acceleration, limits, the sign of Q, the heading form of (34), the square flown by it.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>

#include "bsw/airframe.hpp"
#include "bsw/control.hpp"
#include "bsw/quadrotor.hpp"
#include "bsw/rng.hpp"
#include "bsw/scenario.hpp"
#include "bsw/simulator.hpp"
#include "scenario_edit.hpp"

using namespace bsw;

namespace {

const std::string kDir = std::string(BSW_SOURCE_DIR) + "/scenarios/";
constexpr double kMass = 0.8;

Mat3 table1_inertia() {
  Mat3 j;
  j << 1.0, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.9;
  return j;
}

AirframeParams quad_params(double motor_lag_s = 0.0) {
  AirframeParams a;
  a.mass_kg = kMass;
  a.inertia = table1_inertia();
  a.quadrotor.thrust_max_N = 16.0;
  a.quadrotor.torque_max_Nm = Vec3::Constant(20.0);
  a.quadrotor.motor_time_constant_s = motor_lag_s;
  return a;
}

Quat random_quat(SplitMix64& r, double max_angle) {
  const double x = r.normal(), y = r.normal(), z = r.normal();
  const double angle = r.uniform(0.0, max_angle);
  return Quat(Eigen::AngleAxisd(angle, Vec3(x, y, z).normalized()));
}


/// One quadrotor flying a constant desired acceleration u_F in its heading frame through the
/// cascade at 1 kHz, for t_s seconds, its heading held at 0 by the leaders' heading law (Table 1's
/// attitude gains).
struct Flight {
  AirframeParams a;
  QuadrotorAirframe airframe;
  RigidBodyState x;
  double max_tilt = 0.0;
  bool finite = true;
  explicit Flight(const AirframeParams& params) : a(params), airframe(params) {}
  ThrustTorque step(const Vec3& u_F) {
    const Quat q_WF = heading_of(x.q_WB);
    const Vec3 f = limited_thrust_vector_F(a.quadrotor, a.mass_kg, u_F);
    const double psi_ddot = -1.0 * heading_error(x.q_WB, Quat::Identity()) - 10.0 * heading_rate(x.q_WB, x.omega_B);
    const ThrustTorque demand = cascade(a.quadrotor, a.inertia, q_WF.conjugate() * x.q_WB, x.omega_B, f, psi_ddot, nullptr);
    airframe.hold(x, demand);
    airframe.integrate(x, 1e-3);
    max_tilt = std::max(max_tilt, tilt_of(x.q_WB));
    finite = finite && x.p_W.allFinite() && x.v_W.allFinite() && x.q_WB.coeffs().allFinite() && x.omega_B.allFinite();
    return demand;
  }
  void fly(const Vec3& u_F, double t_s) {
    for (int k = 0; k < static_cast<int>(std::lround(t_s * 1000)); ++k) step(u_F);
  }
};

}  // namespace

TEST_CASE("Quadrotor: hover is an equilibrium with thrust m g and zero torque", "[quadrotor]") {
  const AirframeParams a = quad_params(0.02);
  const Vec3 f = limited_thrust_vector_F(a.quadrotor, a.mass_kg, Vec3::Zero());
  CHECK((f - Vec3(0, 0, -kMass * kGravity)).norm() < 1e-15);
  Vec3 wd;
  const ThrustTorque c = cascade(a.quadrotor, a.inertia, Quat::Identity(), Vec3::Zero(), f, 0.0, &wd);
  CHECK(c.thrust_N == Approx(kMass * kGravity).epsilon(1e-15));
  CHECK(c.torque_B.norm() == 0.0);
  CHECK(wd.norm() == 0.0);
  Flight fl(a);
  fl.x.p_W = Vec3(1, 2, -3);
  fl.fly(Vec3::Zero(), 10.0);
  CHECK((fl.x.p_W - Vec3(1, 2, -3)).norm() < 1e-9);
  CHECK(fl.x.v_W.norm() < 1e-9);
  CHECK(fl.airframe.achieved_accel_W().norm() < 1e-9);
}

TEST_CASE("Quadrotor: a step in the desired acceleration is tracked with its sign and direction", "[quadrotor]") {
  SplitMix64 r(11);
  for (int trial = 0; trial < 12; ++trial) {
    // Within the limits: horizontal up to 4 m/s^2 (below g tan 35 deg), vertical +-3 m/s^2.
    const double ax = r.uniform(-4.0, 4.0) / std::sqrt(2.0), ay = r.uniform(-4.0, 4.0) / std::sqrt(2.0);
    const double az = r.uniform(-3.0, 3.0);
    const Vec3 u(ax, ay, az);
    Flight fl(quad_params(0.02));
    fl.fly(u, 3.0);
    const Vec3 achieved = fl.airframe.achieved_accel_W();
    INFO("u " << u.transpose() << ", achieved " << achieved.transpose());
    CHECK((achieved - u).norm() < 1e-3 * std::max(1.0, u.norm()));
    // Accelerating along +x tilts the thrust axis -b3 towards +x (nose down, FRD).
    const Vec3 thrust_dir = -(fl.x.q_WB * Vec3::UnitZ());
    CHECK(thrust_dir.x() * ax > 0.0);
    CHECK(thrust_dir.y() * ay > 0.0);
    // The velocity it gained is that acceleration over the time, less the attitude loop's lag.
    CHECK(fl.x.v_W.dot(u) > 0.0);
    CHECK((fl.x.v_W / 3.0 - u).norm() < 0.1 * u.norm() + 1e-6);
    CHECK(fl.finite);
  }
}

TEST_CASE("Quadrotor: the demand never exceeds the tilt limit or the thrust range nor turns NaN", "[quadrotor]") {
  const AirframeParams a = quad_params();
  const double inf = std::numeric_limits<double>::infinity(), nan = std::numeric_limits<double>::quiet_NaN();
  for (const Vec3& u : {Vec3(1e6, -1e6, 1e6), Vec3(1e6, 0, -1e6), Vec3(0, 0, 50.0), Vec3(30, 0, 0), Vec3(inf, 0, 0),
                        Vec3(nan, 1, 1), Vec3(0, 0, -inf)}) {
    const Vec3 f = limited_thrust_vector_F(a.quadrotor, a.mass_kg, u);
    INFO("u " << u.transpose() << ", f " << f.transpose());
    REQUIRE(f.allFinite());
    CHECK(-f.z() > 0.0);  // always some thrust up: the axis is defined
    CHECK(std::atan2(f.head<2>().norm(), -f.z()) <= a.quadrotor.tilt_max_rad + 1e-12);
    CHECK(f.norm() <= a.quadrotor.thrust_max_N + 1e-9);
    const ThrustTorque c = clip(a.quadrotor, cascade(a.quadrotor, a.inertia, Quat::Identity(), Vec3::Zero(), f, 0.0, nullptr));
    CHECK(std::isfinite(c.thrust_N));
    CHECK(c.torque_B.allFinite());
  }
  // A NaN demand is clipped to something finite.
  const ThrustTorque c = clip(a.quadrotor, ThrustTorque{nan, Vec3(inf, -inf, nan)});
  CHECK(c.thrust_N == a.quadrotor.thrust_min_N);
  CHECK(c.torque_B == Vec3(20.0, -20.0, 0.0));

  // Flown: 5 s of an impossible horizontal demand, then back to rest. The airframe stays within its limits
  // (its tilt overshoots the set-point's limit by the attitude loop's transient only) and nothing
  // winds up: it comes back to rest as from any other state.
  Flight fl(quad_params(0.02));
  double worst_thrust = 0.0, worst_torque = 0.0;
  for (int k = 0; k < 5000; ++k) {
    fl.step(Vec3(1e3, 1e3, 0.0));
    worst_thrust = std::max(worst_thrust, fl.airframe.applied().thrust_N);
    worst_torque = std::max(worst_torque, fl.airframe.applied().torque_B.cwiseAbs().maxCoeff());
  }
  CHECK(fl.finite);
  CHECK(worst_thrust <= 16.0);
  CHECK(worst_torque <= 20.0);
  INFO("largest tilt " << fl.max_tilt * 180 / kPi << " deg");
  CHECK(fl.max_tilt < a.quadrotor.tilt_max_rad + 2.0 * kPi / 180.0);
  CHECK(fl.max_tilt > a.quadrotor.tilt_max_rad - 1e-3);  // it did fly at the limit
  // The vertical comes first: at the tilt limit it holds its altitude but for the motor lag's
  // transient as it tilts (open loop here; without the priority it would sink at 1.8 m/s^2).
  CHECK(std::abs(fl.x.v_W.z()) < 0.2);
  CHECK(fl.x.v_W.head<2>().norm() == Approx(5.0 * kGravity * std::tan(a.quadrotor.tilt_max_rad)).epsilon(0.05));
  for (int k = 0; k < 30000; ++k) {
    const Vec3 brake = -2.0 * fl.x.v_W;  // a velocity loop back to rest
    fl.step(brake);
  }
  CHECK(fl.finite);
  CHECK(fl.x.v_W.norm() < 1e-3);
  CHECK(tilt_of(fl.x.q_WB) < 1e-3);
}

TEST_CASE("Quadrotor: a motor lag delays thrust by its time constant", "[quadrotor]") {
  const AirframeParams a = quad_params(0.05);
  QuadrotorAirframe af(a);
  RigidBodyState x;
  af.hold(x, ThrustTorque{kMass * kGravity + 1.0, Vec3::Zero()});
  for (int k = 0; k < 50; ++k) af.integrate(x, 1e-3);  // one time constant
  CHECK(af.actual().thrust_N - kMass * kGravity == Approx(1.0 - std::exp(-1.0)).epsilon(1e-6));
  CHECK(af.applied().thrust_N == kMass * kGravity + 1.0);
}

TEST_CASE("Quadrotor: Q and -Q give the same command", "[quadrotor]") {
  const Scenario s = load_scenario(kDir + "square_quadrotor.yaml");
  SplitMix64 r(5);
  for (const int index : {0, 2}) {  // a leader and a follower
    const ControllerParams p = controller_params(s, index);
    REQUIRE(p.quadrotor.has_value());
    for (int trial = 0; trial < 20; ++trial) {
      std::vector<NeighborInput> nbrs(p.g_star_F.size());
      for (auto& nb : nbrs) {
        nb.meas.bearing_B = Vec3(r.normal(), r.normal(), r.normal()).normalized();
        nb.meas.range_m = r.uniform(0.5, 2.0);
        nb.meas.rel_velocity_B = Vec3(r.normal(), r.normal(), r.normal());
        nb.meas.q_ij = random_quat(r, 0.5);
        nb.msg.omega_B = Vec3(r.normal(), r.normal(), r.normal());
        nb.msg.accel_B = Vec3(r.normal(), r.normal(), r.normal());
      }
      std::vector<NeighborInput> flipped = nbrs;
      for (auto& nb : flipped) nb.meas.q_ij = Quat(-nb.meas.q_ij.coeffs());
      const Quat q = random_quat(r, 0.6);
      const LeaderReference ref{Vec3(1, 0, 0), Vec3(0.5, 0, 0), Vec3::Zero(), random_quat(r, 1.0), Vec3(0, 0, 0.1), Vec3(0, 0, 0.01)};
      LeaderReference ref_flipped = ref;
      ref_flipped.q_WD = Quat(-ref.q_WD.coeffs());
      const LeaderNavigation nav{Vec3::Zero(), Vec3::Zero()};
      ControllerInputs a, b;
      a.own = {q, Vec3(0.1, -0.2, 0.3), Vec3::Zero()};
      b.own = {Quat(-q.coeffs()), a.own.omega_B, Vec3::Zero()};
      a.neighbors = &nbrs;
      b.neighbors = &flipped;
      a.reference = &ref;
      b.reference = &ref_flipped;
      a.navigation = b.navigation = &nav;
      const auto ca = std::get<ThrustTorque>(step(p, a).command);
      const auto cb = std::get<ThrustTorque>(step(p, b).command);
      CHECK(std::abs(ca.thrust_N - cb.thrust_N) < 1e-12);
      CHECK((ca.torque_B - cb.torque_B).norm() < 1e-9);
    }
  }
}

TEST_CASE("Quadrotor: heading_rate is the derivative of the heading at any tilt and rate", "[quadrotor]") {
  SplitMix64 r(3);
  for (int trial = 0; trial < 50; ++trial) {
    const Quat q = random_quat(r, 1.2);
    const Vec3 w(r.normal(), r.normal(), r.normal());
    const double h = 1e-6;
    const auto psi = [](const Quat& x) { return 2.0 * std::atan2(heading_of(x).z(), heading_of(x).w()); };
    const Quat q1 = (q * Quat(Eigen::AngleAxisd(w.norm() * h, w.normalized()))).normalized();
    const Quat q0 = (q * Quat(Eigen::AngleAxisd(-w.norm() * h, w.normalized()))).normalized();
    double d = psi(q1) - psi(q0);
    d = std::remainder(d, 2.0 * kPi);
    CHECK(heading_rate(q, w) == Approx(d / (2 * h)).margin(1e-6));
    // It does not depend on the absolute heading.
    CHECK(heading_rate(yaw_quat(r.uniform(-3, 3)) * q, w) == Approx(heading_rate(q, w)).margin(1e-12));
  }
}

TEST_CASE("Quadrotor: the square flies every phase of the four cases below 1e-2", "[quadrotor][simulation]") {
  const Scenario s = load_scenario(kDir + "square_quadrotor.yaml");
  REQUIRE(s.dynamics == Dynamics::quadrotor);
  const RunSummary r = simulate(s, {});
  REQUIRE(r.phases.size() == 5);
  for (const auto& ph : r.phases) {
    INFO(ph.name << ": bearing " << ph.max_bearing_error_end << ", attitude " << ph.max_attitude_error_end);
    CHECK(ph.max_bearing_error_end < 1e-2);
    CHECK(ph.max_attitude_error_end < 1e-2);
  }
  CHECK(r.final.max_bearing_error_end < 1e-2);
  CHECK(r.pass());
}

TEST_CASE("Quadrotor: under tight limits the airframe stays within them and the demands saturate with nothing wound up", "[quadrotor][simulation][runfolder]") {
  // square_quadrotor.yaml with a 4 degree tilt, 7.7 to 8.0 N of thrust (hover: 7.85 N) and
  // 5 N m of torque: the acquisition's demands saturate the tilt and the torque for a second.
  std::string text = test::shipped_scenario("square_quadrotor.yaml");
  const auto replace = [&](const std::string& a, const std::string& b) {
    const size_t at = text.find(a);
    REQUIRE(at != std::string::npos);
    text.replace(at, a.size(), b);
  };
  replace("thrust: {min: 0.0, max: 16.0}", "thrust: {min: 7.7, max: 8.0}");
  replace("tilt_max_deg: 35.0", "tilt_max_deg: 4.0");
  replace("torque_max: 20.0", "torque_max: 5.0");
  const Scenario s = parse_scenario(text, "tight.yaml");
  const std::string dir = (std::filesystem::temp_directory_path() / ("bsw_tight_" + std::to_string(::getpid()))).string();
  SimOptions opt;
  opt.out_dir = dir;
  opt.duration_s = 40.0;
  const RunSummary r = simulate(s, opt);
  CHECK(r.pass());
  CHECK(r.final.max_bearing_error_end < 1e-3);

  std::ifstream csv(dir + "/actuators.csv");
  std::string line;
  std::getline(csv, line);
  REQUIRE(line.rfind("t,agent,ux,uy,uz,ux_limited", 0) == 0);
  int rows = 0, accel_cut = 0, torque_cut = 0;
  double max_tilt = 0.0, max_thrust = 0.0, min_thrust = 1e9, max_torque = 0.0, max_torque_demand = 0.0;
  while (std::getline(csv, line)) {
    std::vector<double> v;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) v.push_back(std::stod(cell));
    REQUIRE(v.size() == 18);
    for (const double x : v) REQUIRE(std::isfinite(x));
    ++rows;
    max_thrust = std::max(max_thrust, v[9]);
    min_thrust = std::min(min_thrust, v[9]);
    for (int k = 13; k < 16; ++k) max_torque = std::max(max_torque, std::abs(v[static_cast<size_t>(k)]));
    for (int k = 10; k < 13; ++k) max_torque_demand = std::max(max_torque_demand, std::abs(v[static_cast<size_t>(k)]));
    max_tilt = std::max(max_tilt, v[16]);
    const int sat = static_cast<int>(v[17]);
    accel_cut += (sat & 1) != 0;
    torque_cut += (sat & 4) != 0;
  }
  std::filesystem::remove_all(dir);
  CHECK(rows == 4 * 4000);  // every logged tick but the last, 4 agents
  INFO("tilt " << max_tilt * 180 / kPi << " deg, thrust " << min_thrust << ".." << max_thrust << " N, torque "
               << max_torque << " N m (demanded " << max_torque_demand << "), samples cut: accel " << accel_cut
               << ", torque " << torque_cut);
  CHECK(max_thrust <= 8.0);
  CHECK(min_thrust >= 7.7);
  CHECK(max_torque <= 5.0);
  CHECK(max_torque_demand > 5.0);  // the limits really acted
  CHECK(max_tilt < 4.0 * kPi / 180.0 + 1e-3);
  CHECK(accel_cut > 50);
  CHECK(torque_cut > 5);
}

TEST_CASE("Quadrotor: the loader refuses limits that cannot fly", "[quadrotor][scenario]") {
  const std::string base = test::shipped_scenario("square_quadrotor.yaml");
  const auto refused = [&](const std::string& a, const std::string& b) { return test::loader_answer(base, a, b, "q.yaml"); };
  CHECK_THAT(refused("thrust: {min: 0.0, max: 16.0}", "thrust: {min: 0.0, max: 7.0}"),
             Catch::Contains("agents[0].mass: its hover thrust m g = 7.845") && Catch::Contains("outside quadrotor.thrust"));
  CHECK_THAT(refused("thrust: {min: 0.0, max: 16.0}", "thrust: {min: 9.0, max: 8.0}"), Catch::Contains("quadrotor.thrust: min must be below max"));
  CHECK_THAT(refused("tilt_max_deg: 35.0", "tilt_max_deg: 90.0"), Catch::Contains("quadrotor.tilt_max_deg: must be within (0, 90)"));
  CHECK_THAT(refused("torque_max: 20.0", "torque_max: [1, 0, 1]"), Catch::Contains("quadrotor.torque_max: must be positive"));
  CHECK_THAT(refused("motor_time_constant: 0.02", "motor_time_constant: 0.001"), Catch::Contains("below two integration steps"));
  CHECK_THAT(refused("k_rate: 25.0", "k_rate: 600.0"), Catch::Contains("the discrete rate loop would ring"));
  CHECK_THAT(refused("dynamics: quadrotor ", "dynamics: double_integrator "), Catch::Contains("quadrotor: only with dynamics: quadrotor"));
  CHECK_THAT(refused("tilt_max_deg: 35.0", "tilt_max: 35.0"), Catch::Contains("quadrotor.tilt_max: unknown key"));
  CHECK(refused("tilt_max_deg: 35.0", "tilt_max_deg: 30.0") == "accepted");
}
