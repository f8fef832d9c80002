// The sensor models (bsw/sensor.hpp): exact by default, each noise with its sigma, the field of
// view, rate, latency and dropout, the gyro; the square with realistic sensors, its bound, what
// dominates it, and its reproducibility.
#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>
#include <iterator>

#include "bsw/scenario.hpp"
#include "bsw/sensor.hpp"
#include "bsw/simulator.hpp"
#include "scenario_edit.hpp"

using namespace bsw;

namespace {
const std::string kDir = std::string(BSW_SOURCE_DIR) + "/scenarios/";

RigidBodyState at(const Vec3& p, const Vec3& v = Vec3::Zero()) {
  RigidBodyState x;
  x.p_W = p;
  x.v_W = v;
  return x;
}

}  // namespace

TEST_CASE("Sensor: the default is exact, every step, and draws nothing", "[sensor]") {
  Sensor s;
  const RigidBodyState self = at(Vec3(0, 0, 0)), other = at(Vec3(1, 2, 2), Vec3(0.5, 0, 0));
  for (int k = 0; k < 5; ++k) {
    const auto m = s.measure(k, self, other, 0.0);
    REQUIRE(m.has_value());
    const RelativeMeasurement e = sense(self, other);
    CHECK(m->bearing_B == e.bearing_B);
    CHECK(m->range_m == e.range_m);
    CHECK(m->rel_velocity_B == e.rel_velocity_B);
    CHECK(m->q_ij.coeffs() == e.q_ij.coeffs());
  }
  Gyro g(GyroParams{}, 7);
  CHECK(g.read(Vec3(0.1, 0.2, 0.3)) == Vec3(0.1, 0.2, 0.3));
}

TEST_CASE("Sensor: each noise has its sigma", "[sensor]") {
  SensorParams p;
  p.bearing_sigma_rad = 0.01;
  p.range_sigma_m = 0.05;
  p.velocity_sigma_m_s = 0.02;
  p.attitude_sigma_rad = 0.02;
  Sensor s(p, 3);
  const RigidBodyState self = at(Vec3(0, 0, 0)), other = at(Vec3(0, 3, 4));
  const RelativeMeasurement e = sense(self, other);
  double angle2 = 0.0, range2 = 0.0, vel2 = 0.0, att2 = 0.0;
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    const auto m = s.measure(k, self, other, 0.0);
    REQUIRE(m.has_value());
    CHECK(std::abs(m->bearing_B.norm() - 1.0) < 1e-12);
    angle2 += std::pow(std::acos(std::clamp(m->bearing_B.dot(e.bearing_B), -1.0, 1.0)), 2);
    range2 += std::pow(m->range_m - 5.0, 2);
    vel2 += m->rel_velocity_B.squaredNorm();
    att2 += std::pow(2.0 * std::asin(std::min(1.0, m->q_ij.vec().norm())), 2);
  }
  // Two perpendicular axes of sigma each: the angle's mean square is 2 sigma^2; three for the others.
  CHECK(std::sqrt(angle2 / n) == Approx(std::sqrt(2.0) * 0.01).epsilon(0.03));
  CHECK(std::sqrt(range2 / n) == Approx(0.05).epsilon(0.03));
  CHECK(std::sqrt(vel2 / n) == Approx(std::sqrt(3.0) * 0.02).epsilon(0.03));
  CHECK(std::sqrt(att2 / n) == Approx(std::sqrt(3.0) * 0.02).epsilon(0.03));
}

TEST_CASE("Sensor: field of view, rate, latency and dropout", "[sensor]") {
  const RigidBodyState self = at(Vec3(0, 0, 0));
  SECTION("a neighbour behind is outside a 180 degree field of view, one ahead is seen") {
    SensorParams p;
    p.field_of_view_rad = kPi;
    Sensor s(p, 1);
    CHECK(s.measure(0, self, at(Vec3(1, 0.5, 0)), 0.0).has_value());
    CHECK_FALSE(s.measure(1, self, at(Vec3(-1, 0.5, 0)), 0.0).has_value());
  }
  SECTION("at a tenth of the control rate, with 3 steps of latency, a capture is held for its period") {
    SensorParams p;
    p.period_steps = 10;
    p.latency_periods = 3;
    Sensor s(p, 1);
    for (int k = 0; k < 40; ++k) {
      const auto m = s.measure(k, self, at(Vec3(1.0 + k, 0, 0)), 0.0);  // the neighbour moves 1 m per step
      if (k < 3) {
        CHECK_FALSE(m.has_value());
        continue;
      }
      REQUIRE(m.has_value());
      const int captured = ((k - 3) / 10) * 10;
      CHECK(m->range_m == Approx(1.0 + captured));
    }
  }
  SECTION("a lost capture leaves a gap until the next one is due; about the dropout's share is lost") {
    SensorParams p;
    p.period_steps = 4;
    p.dropout = 0.2;
    Sensor s(p, 9);
    int seen = 0;
    const int n = 40000;
    for (int k = 0; k < n; ++k) seen += s.measure(k, self, at(Vec3(1, 0, 0)), 0.0).has_value();
    CHECK(1.0 - static_cast<double>(seen) / n == Approx(0.2).margin(0.01));
  }
}

TEST_CASE("Gyro: a constant bias per agent beside white noise", "[sensor]") {
  GyroParams p;
  p.sigma_rad_s = 0.01;
  p.bias_sigma_rad_s = 0.002;
  Gyro g(p, sensor_seed(1, 3, -1));
  Vec3 mean = Vec3::Zero();
  double var = 0.0;
  const int n = 40000;
  for (int k = 0; k < n; ++k) {
    const Vec3 r = g.read(Vec3::Zero());
    mean += r / n;
    var += (r - g.bias()).squaredNorm() / n;
  }
  CHECK(g.bias().norm() > 0.0);
  CHECK((mean - g.bias()).norm() < 5.0 * 0.01 / std::sqrt(n) * std::sqrt(3.0));
  CHECK(std::sqrt(var / 3.0) == Approx(0.01).epsilon(0.03));
  // Another agent's gyro has another bias.
  Gyro h(p, sensor_seed(1, 4, -1));
  CHECK((h.bias() - g.bias()).norm() > 1e-6);
}

TEST_CASE("square_sensors.yaml: every phase within the stated bound, the gyro bias sets the attitude's, the run is its seed's", "[sensor][simulation]") {
  const Scenario s = load_scenario(kDir + "square_sensors.yaml");
  const RunSummary r = simulate(s, {});
  for (const auto& ph : r.phases) {
    INFO(ph.name << ": bearing " << ph.max_bearing_error_end << ", attitude " << ph.max_attitude_error_end);
    CHECK(ph.max_bearing_error_end < 0.1);
    CHECK(ph.max_attitude_error_end < 0.05);
  }
  CHECK(r.pass());
  // The noise is real: far above the exact square's 1e-3.
  CHECK(r.phases[3].max_attitude_error_end > 1e-2);

  // Reproducible from its seed: the same states bit for bit.
  Simulation a(s), b(s);
  for (int k = 0; k < 20000; ++k) {
    a.step();
    b.step();
  }
  for (size_t i = 0; i < a.states().size(); ++i) CHECK(a.states()[i].p_W == b.states()[i].p_W);

  // What sets the attitude's bound: the gyros' biases. (34) damps omega_i - omega_j as measured,
  // so biased gyros hold relative attitudes about (k_omega / k_q) (b_i - b_j) apart. Without the
  // bias the attitude error falls tenfold; with the bias doubled it doubles. (The bearing error is
  // the sum of every noise, and no one of them dominates it.)
  const auto with_bias = [&](const std::string& bias) {
    std::string text = test::shipped_scenario("square_sensors.yaml");
    const std::string from = "bias_sigma_deg_s: 0.05";
    const size_t at = text.find(from);
    REQUIRE(at != std::string::npos);
    text.replace(at, from.size(), "bias_sigma_deg_s: " + bias);
    return simulate(parse_scenario(text, "bias.yaml"), {});
  };
  const RunSummary none = with_bias("0.0"), doubled = with_bias("0.1");
  INFO("descent end, attitude: bias 0 " << none.phases[3].max_attitude_error_end << ", 0.05 deg/s "
                                         << r.phases[3].max_attitude_error_end << ", 0.1 deg/s "
                                         << doubled.phases[3].max_attitude_error_end);
  CHECK(none.phases[3].max_attitude_error_end < 0.1 * r.phases[3].max_attitude_error_end);
  CHECK(doubled.phases[3].max_attitude_error_end / r.phases[3].max_attitude_error_end == Approx(2.0).epsilon(0.15));
}

TEST_CASE("Sensor: the loader reads sensor: and refuses what cannot be", "[sensor][scenario]") {
  const Scenario s = load_scenario(kDir + "square_sensors.yaml");
  CHECK(s.sensor.period_steps == 20);
  CHECK(s.sensor.latency_periods == 20);
  CHECK(s.sensor.bearing_sigma_rad == Approx(0.5 * kPi / 180));
  CHECK(s.gyro.bias_sigma_rad_s == Approx(0.05 * kPi / 180));
  CHECK(load_scenario(kDir + "square.yaml").sensor.exact());
  const std::string base = test::shipped_scenario("square_sensors.yaml");
  const auto refused = [&](const std::string& a, const std::string& b) { return test::loader_answer(base, a, b, "s.yaml"); };
  CHECK_THAT(refused("rate_hz: 50", "rate_hz: 300"), Catch::Contains("sensor.rate_hz: control_hz must be an integer multiple of it"));
  CHECK_THAT(refused("dropout: 0.05", "dropout: 1.0"), Catch::Contains("sensor.dropout: must be in [0, 1)"));
  CHECK_THAT(refused("range_sigma: 0.05", "range_sigma: -1"), Catch::Contains("sensor.range_sigma: must not be negative"));
  CHECK_THAT(refused("latency_periods: 20", "latency_periods: -2"), Catch::Contains("sensor.latency_periods: must not be negative"));
  CHECK_THAT(refused("range_sigma: 0.05", "range_sigma: 0.05\n  fov: 90"), Catch::Contains("sensor.fov: unknown key"));
}
