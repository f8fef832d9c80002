// The check of every received sample (sample_check.hpp): each cause is caught, alone, and honest
// samples, the in-process simulator's own, pass. Over DDS, with a rogue participant publishing
// into running swarms: tests/py/test_dds.py, TestRogueSamples.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

#include "bsw/sample_check.hpp"
#include "bsw/simulator.hpp"

using namespace bsw;

namespace {
const std::string kDir = std::string(BSW_SOURCE_DIR) + "/scenarios/";
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

RigidBodyState honest_state() {
  RigidBodyState x;
  x.p_W = {1.0, -2.0, -3.0};
  x.v_W = {0.5, 0.0, 0.1};
  x.q_WB = Quat(Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()));
  x.omega_B = {0.01, 0.02, -0.03};
  return x;
}
}  // namespace

TEST_CASE("every field of a state and a broadcast and a reference is checked for NaN and infinity", "[sample_check]") {
  REQUIRE_FALSE(check_value(honest_state()).has_value());
  for (double bad : {kNaN, kInf, -kInf}) {
    for (int field = 0; field < 4; ++field) {
      for (int c = 0; c < 3; ++c) {
        RigidBodyState x = honest_state();
        Vec3* v[] = {&x.p_W, &x.v_W, nullptr, &x.omega_B};
        if (field == 2) {
          x.q_WB.coeffs()[c] = bad;
        } else {
          (*v[field])[c] = bad;
        }
        CAPTURE(bad, field, c);
        REQUIRE(check_value(x) == Reject::non_finite);
      }
    }
    NeighborBroadcast b;
    b.omega_B.y() = bad;
    REQUIRE(check_value(b) == Reject::non_finite);
    b = NeighborBroadcast{};
    b.accel_B.z() = bad;
    REQUIRE(check_value(b) == Reject::non_finite);
    LeaderReference r;
    REQUIRE_FALSE(check_value(r, 1.0).has_value());
    r.domega_D.x() = bad;
    REQUIRE(check_value(r, 1.0) == Reject::non_finite);
    REQUIRE(check_value(LeaderReference{}, bad) == Reject::non_finite);
  }
  REQUIRE_FALSE(check_value(NeighborBroadcast{}).has_value());
}

TEST_CASE("an actuator sample: finite numbers with a thrust not negative and a tilt from 0 to pi", "[sample_check]") {
  ActuatorSample a;
  a.applied.thrust_N = a.demand.thrust_N = 7.8;
  a.tilt_rad = 0.3;
  REQUIRE_FALSE(check_value(a).has_value());
  for (double bad : {kNaN, kInf}) {
    for (int field = 0; field < 7; ++field) {
      ActuatorSample b = a;
      double* v[] = {&b.accel_demand_F.x(), &b.accel_limited_F.y(), &b.demand.thrust_N, &b.applied.thrust_N,
                     &b.demand.torque_B.z(), &b.applied.torque_B.x(), &b.tilt_rad};
      *v[field] = bad;
      CAPTURE(bad, field);
      CHECK(check_value(b) == Reject::non_finite);
    }
  }
  ActuatorSample b = a;
  b.applied.thrust_N = -0.1;
  CHECK(check_value(b) == Reject::invalid_value);
  b = a;
  b.tilt_rad = -1e-9;
  CHECK(check_value(b) == Reject::invalid_value);
  b.tilt_rad = 3.2;
  CHECK(check_value(b) == Reject::invalid_value);
  b.tilt_rad = kPi;
  CHECK_FALSE(check_value(b).has_value());
}

TEST_CASE("a quaternion off unit norm by more than 1e-6 is rejected and one within it passes", "[sample_check]") {
  RigidBodyState x = honest_state();
  x.q_WB.coeffs() *= 1.0 + 0.9e-6;
  REQUIRE_FALSE(check_value(x).has_value());
  x.q_WB.coeffs() *= (1.0 + 1.2e-6) / (1.0 + 0.9e-6);
  REQUIRE(check_value(x) == Reject::non_unit_quaternion);
  x.q_WB = Quat(5.0, 0.0, 0.0, 0.0);  // norm 5, as a rogue sent in the measurement
  REQUIRE(check_value(x) == Reject::non_unit_quaternion);
  x.q_WB = Quat(0.0, 0.0, 0.0, 0.0);
  REQUIRE(check_value(x) == Reject::non_unit_quaternion);
  LeaderReference r;
  r.q_WD = Quat(0.5, 0.5, 0.5, 0.6);
  REQUIRE(check_value(r, 1.0) == Reject::non_unit_quaternion);
  REQUIRE(check_value(LeaderReference{}, 0.0) == Reject::invalid_value);
  REQUIRE(check_value(LeaderReference{}, -1.0) == Reject::invalid_value);
}

TEST_CASE("the header: sender and step window and stamp", "[sample_check]") {
  const double hz = 200.0;
  const StepWindow w = window_around(1000, hz, 42000);
  REQUIRE(w.first == 1000 - 200);
  REQUIRE(w.last == 1000 + 200);
  const StampRule sim{true, hz, 0.0};
  const double t = 1000.0 / hz;
  REQUIRE_FALSE(check_header(3, 1000, t, 3, w, sim).has_value());
  SECTION("a sender id that is not the topic's") {
    REQUIRE(check_header(7, 1000, t, 3, w, sim) == Reject::wrong_sender);
    REQUIRE(check_header(3ull << 32 | 3, 1000, t, 3, w, sim) == Reject::wrong_sender);
  }
  SECTION("steps beyond either edge of the window, near the largest uint64, and in the past") {
    REQUIRE_FALSE(check_header(3, 1200, 1200 / hz, 3, w, sim).has_value());
    REQUIRE(check_header(3, 1201, 1201 / hz, 3, w, sim) == Reject::step_outside_window);
    REQUIRE_FALSE(check_header(3, 800, 800 / hz, 3, w, sim).has_value());
    REQUIRE(check_header(3, 799, 799 / hz, 3, w, sim) == Reject::step_outside_window);
    REQUIRE(check_header(3, 3, 3 / hz, 3, w, sim) == Reject::step_outside_window);
    const std::uint64_t huge = std::numeric_limits<std::uint64_t>::max() - 5;
    REQUIRE(check_header(3, huge, t, 3, w, sim) == Reject::step_outside_window);
    // As an int64 it is negative: the window must not wrap it into range.
    REQUIRE(check_header(3, huge, t, 3, StepWindow{-10, 10}, sim) == Reject::step_outside_window);
  }
  SECTION("the window is at least 64 steps wide each way, stops at 0 and at the run's end") {
    REQUIRE(step_window_half_width(10.0) == 64);
    REQUIRE(step_window_half_width(1000.0) == 1000);
    const StepWindow start = window_around(5, 50.0, 7500);
    REQUIRE((start.first == 0 && start.last == 69));
    const StepWindow end = window_around(7490, 50.0, 7500);
    REQUIRE(end.last == 7500);
    REQUIRE(end.contains(7500));
    REQUIRE_FALSE(end.contains(7501));
  }
  SECTION("simulated clock: the stamp is k / control_hz to the last bit") {
    REQUIRE(check_header(3, 1000, std::nextafter(t, 10.0), 3, w, sim) == Reject::stamp);
    REQUIRE(check_header(3, 1000, t + 3600.0, 3, w, sim) == Reject::stamp);
    REQUIRE(check_header(3, 1000, kNaN, 3, w, sim) == Reject::non_finite);
  }
  SECTION("real time: the stamp within 5 s of the receiver's wall clock") {
    const double now = 1.8e9;
    const StampRule rt{false, hz, now};
    REQUIRE_FALSE(check_header(3, 1000, now - 0.002, 3, w, rt).has_value());
    REQUIRE_FALSE(check_header(3, 1000, now + 4.9, 3, w, rt).has_value());
    REQUIRE(check_header(3, 1000, now + 3600.0, 3, w, rt) == Reject::stamp);  // an hour ahead
    REQUIRE(check_header(3, 1000, now - 5.1, 3, w, rt) == Reject::stamp);
    REQUIRE(check_header(3, 1000, kInf, 3, w, rt) == Reject::non_finite);
  }
}

TEST_CASE("rejections are counted by cause and the first of each cause says so", "[sample_check]") {
  RejectCounts n;
  REQUIRE(n.describe() == "none");
  REQUIRE(n.add(Reject::stamp));
  REQUIRE_FALSE(n.add(Reject::stamp));
  REQUIRE(n.add(Reject::non_finite));
  REQUIRE_FALSE(n.add(Reject::stamp));
  REQUIRE(n.count(Reject::stamp) == 3);
  REQUIRE(n.count(Reject::wrong_sender) == 0);
  REQUIRE(n.total() == 4);
  REQUIRE(n.describe() == "non_finite 1, stamp 3");
  for (int c = 0; c < kRejectCauses; ++c) REQUIRE(std::string(reject_name(static_cast<Reject>(c))) != "unknown");
}

TEST_CASE("every sample the in-process square produces passes the check", "[sample_check]") {
  const Scenario s = load_scenario(kDir + "square.yaml");
  Simulation sim(s);
  const double hz = s.rates.control_hz;
  const std::int64_t k_end = 20000;
  std::int64_t checked = 0;
  for (std::int64_t k = 0; k < k_end; ++k) {
    sim.step();
    const StepWindow w = window_around(sim.tick(), hz, k_end);
    for (size_t i = 0; i < s.agents.size(); ++i) {
      const RigidBodyState& x = sim.states()[i];
      REQUIRE_FALSE(check_value(x).has_value());
      REQUIRE_FALSE(check_header(static_cast<std::uint64_t>(s.agents[i].id), static_cast<std::uint64_t>(sim.tick()),
                                 tick_time(sim.tick(), hz), s.agents[i].id, w, StampRule{true, hz, 0.0})
                        .has_value());
      ++checked;
    }
  }
  REQUIRE(checked == 4 * k_end);
}

TEST_CASE("a receiver's window: its own step in lockstep and the common grid's in real time", "[sample_check]") {
  const double hz = 50.0;
  REQUIRE((receiver_window(true, 1000, hz, 7500, 0.0, 0.0).first == 936 && receiver_window(true, 1000, hz, 7500, 0.0, 0.0).last == 1064));
  REQUIRE((receiver_window(true, -1, hz, 7500, 0.0, 0.0).first == 0 && receiver_window(true, -1, hz, 7500, 0.0, 0.0).last == 7500));
  const double start = 1.8e9;
  // 20 s into the flight: step 1000 of the grid; a receiver on time is there too.
  const StepWindow w = receiver_window(false, 1000, hz, 7500, start, start + 20.01);
  REQUIRE((w.first == 936 && w.last == 1064));
  // 29 s before the common start: step 0's announcements are in the window.
  const StepWindow before = receiver_window(false, 0, hz, 7500, start, start - 29.0);
  REQUIRE(before.contains(0));
  REQUIRE_FALSE(before.contains(65));
  // A receiver 3 s late (an overloaded machine): its neighbours, as late, send its own step.
  const StepWindow late = receiver_window(false, 850, hz, 7500, start, start + 20.01);
  REQUIRE((late.first == 850 - 64 && late.last == 1064));
  REQUIRE(receiver_window(false, -1, hz, 7500, start, start + 20.01).first == 936);
  const StepWindow no_start = receiver_window(false, 0, hz, 7500, 0.0, start);
  REQUIRE((no_start.first == 0 && no_start.last == 7500));
}
