// The sensor models (bsw/sensor.hpp): exact by default, each noise with its sigma, the field of
// view, rate, latency and dropout, the gyro; the square with realistic sensors, its bound, what
// dominates it, and its reproducibility.
#include <catch2/catch.hpp>

#include <array>
#include <cmath>
#include <fstream>
#include <iterator>
#include <string>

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

TEST_CASE("Sensor: the default is exact at every step and draws nothing", "[sensor]") {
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

namespace {
// The mean and standard deviation of n draws (Welford's update: no cancellation).
class Moments {
 public:
  void add(double x) {
    ++n_;
    const double d = x - mean_;
    mean_ += d / n_;
    m2_ += d * (x - mean_);
  }
  long n() const { return n_; }
  double mean() const { return mean_; }
  double sd() const { return std::sqrt(m2_ / (n_ - 1)); }

 private:
  long n_ = 0;
  double mean_ = 0.0, m2_ = 0.0;
};

// The bounds for n draws of N(0, sigma^2). The sample mean is N(0, sigma^2 / n). The sample
// variance s^2 has Var(s^2) = 2 sigma^4 / (n - 1), so s / sigma = 1 + (s^2 / sigma^2 - 1) / 2 has
// the standard deviation 1 / sqrt(2 (n - 1)). Each bound is five of those standard deviations: a
// right model fails one check with probability 6e-7 (and every stream is seeded: a pass is a pass
// on every machine). What they refuse: an offset of c with |c| > 5 sigma / sqrt(n) (plus the
// sample's own error), and a sigma off by more than 5 / sqrt(2 (n - 1)).
bool mean_is_zero(const Moments& m, double sigma) { return std::abs(m.mean()) < 5.0 * sigma / std::sqrt(m.n()); }
bool spread_is(const Moments& m, double sigma) {
  return std::abs(m.sd() / sigma - 1.0) < 5.0 / std::sqrt(2.0 * (m.n() - 1));
}

// The noise of each quantity, per axis on which it is drawn: its mean and its spread are checked
// apart, so that neither an offset nor a wrong sigma hides in a right RMS.
constexpr double kBearingSigma = 0.01, kRangeSigma = 0.05, kVelocitySigma = 0.02, kAttitudeSigma = 0.02;
SensorParams noisy_params(double scale = 1.0) {
  SensorParams p;
  p.bearing_sigma_rad = kBearingSigma * scale;
  p.range_sigma_m = kRangeSigma * scale;
  p.velocity_sigma_m_s = kVelocitySigma * scale;
  p.attitude_sigma_rad = kAttitudeSigma * scale;
  return p;
}

struct NoiseSample {
  std::array<Moments, 2> bearing;   // the bearing's rotation, on two axes perpendicular to it [rad]
  Moments range;                    // [m]
  std::array<Moments, 3> velocity;  // [m/s]
  std::array<Moments, 3> attitude;  // Q_ij's rotation vector [rad]
};

// n measurements of a neighbour 5 m away, both at rest and level, their errors per axis;
// range_offset_m is added to every range (a biased sensor, for the checks' own test).
NoiseSample sample_noise(const SensorParams& p, int n, double range_offset_m = 0.0) {
  Sensor s(p, 3);
  const RigidBodyState self = at(Vec3(0, 0, 0)), other = at(Vec3(0, 3, 4));
  const Vec3 g = sense(self, other).bearing_B;  // (0, 0.6, 0.8)
  const Vec3 u = Vec3::UnitX(), w = g.cross(u);  // two unit axes perpendicular to g, of the test's choosing
  NoiseSample out;
  for (int k = 0; k < n; ++k) {
    const auto m = s.measure(k, self, other, 0.0);
    REQUIRE(m.has_value());
    REQUIRE(std::abs(m->bearing_B.norm() - 1.0) < 1e-12);
    // The rotation that took g to the measured bearing, as the angle along the direction it moved:
    // the rotation vector turned by 90 degrees about g, N(0, sigma^2) on every axis of the plane.
    const Vec3 d = m->bearing_B - m->bearing_B.dot(g) * g;
    const double angle = std::atan2(d.norm(), m->bearing_B.dot(g));
    const Vec3 r = d.norm() > 0.0 ? Vec3(angle * d.normalized()) : Vec3::Zero();
    out.bearing[0].add(r.dot(u));
    out.bearing[1].add(r.dot(w));
    out.range.add(m->range_m + range_offset_m - 5.0);
    for (int i = 0; i < 3; ++i) out.velocity[i].add(m->rel_velocity_B[i]);
    // Q_ij's rotation vector: the truth is the identity, and the canonical sign has w >= 0.
    const double vn = m->q_ij.vec().norm();
    const Vec3 phi = vn > 0.0 ? Vec3(2.0 * std::atan2(vn, m->q_ij.w()) / vn * m->q_ij.vec()) : Vec3::Zero();
    for (int i = 0; i < 3; ++i) out.attitude[i].add(phi[i]);
  }
  return out;
}

// Every axis of the sample whose mean or spread is not that of N(0, sigma^2), as "NAME mean X; "
// or "NAME sd X; " (empty: every axis passes both).
std::string noise_problems(const NoiseSample& x) {
  std::string out;
  const auto judge = [&](const std::string& name, const Moments& m, double sigma) {
    if (!mean_is_zero(m, sigma)) out += name + " mean " + std::to_string(m.mean()) + "; ";
    if (!spread_is(m, sigma)) out += name + " sd " + std::to_string(m.sd()) + "; ";
  };
  for (int i = 0; i < 2; ++i) judge("bearing[" + std::to_string(i) + "]", x.bearing[i], kBearingSigma);
  judge("range", x.range, kRangeSigma);
  for (int i = 0; i < 3; ++i) judge("velocity[" + std::to_string(i) + "]", x.velocity[i], kVelocitySigma);
  for (int i = 0; i < 3; ++i) judge("attitude[" + std::to_string(i) + "]", x.attitude[i], kAttitudeSigma);
  return out;
}

// The biases of count agents' gyros (seeds 1..count as sensor_seed gives them), every axis.
Moments gyro_biases(const GyroParams& p, int count) {
  Moments m;
  for (int id = 1; id <= count; ++id) {
    const Gyro g(p, sensor_seed(1, id, -1));
    for (int i = 0; i < 3; ++i) m.add(g.bias()[i]);
  }
  return m;
}
}  // namespace

TEST_CASE("Sensor: each noise has zero mean and its sigma on every axis", "[sensor]") {
  const NoiseSample x = sample_noise(noisy_params(), 20000);
  INFO("range: mean " << x.range.mean() << ", sd " << x.range.sd() << "; bearing[0]: mean " << x.bearing[0].mean()
                      << ", sd " << x.bearing[0].sd() << "; attitude[2]: mean " << x.attitude[2].mean() << ", sd "
                      << x.attitude[2].sd());
  CHECK(noise_problems(x) == "");
}

TEST_CASE("Sensor: the noise checks refuse an offset of 0.1 sigma and a sigma 20 % off", "[sensor]") {
  // At n = 20000 the mean's bound is 5 / sqrt(20000) = 0.035 sigma and the spread's
  // 5 / sqrt(39998) = 2.5 %: an offset of 0.1 sigma is 3 bounds out, a sigma 20 % off 8. (The RMS
  // of the range with that offset, sqrt(1 + 0.1^2) = 1.005 sigma, is within the 3 % the RMS
  // alone was allowed.)
  const NoiseSample offset = sample_noise(noisy_params(), 20000, 0.1 * kRangeSigma);
  CHECK(noise_problems(offset) == "range mean " + std::to_string(offset.range.mean()) + "; ");
  const std::string high = noise_problems(sample_noise(noisy_params(1.2), 20000));
  const std::string low = noise_problems(sample_noise(noisy_params(0.8), 20000));
  INFO("sigma 1.2: " << high << "\nsigma 0.8: " << low);
  for (const char* axis : {"bearing[0] sd", "bearing[1] sd", "range sd", "velocity[0] sd", "velocity[1] sd",
                           "velocity[2] sd", "attitude[0] sd", "attitude[1] sd", "attitude[2] sd"}) {
    CHECK(high.find(axis) != std::string::npos);
    CHECK(low.find(axis) != std::string::npos);
  }
}

TEST_CASE("Sensor: field of view and rate and latency and dropout", "[sensor]") {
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

TEST_CASE("Gyro: white noise of zero mean and its sigma per axis beside a constant bias per agent", "[sensor]") {
  GyroParams p;
  p.sigma_rad_s = 0.01;
  p.bias_sigma_rad_s = 0.002;
  Gyro g(p, sensor_seed(1, 3, -1));
  std::array<Moments, 3> noise;
  const int n = 40000;
  for (int k = 0; k < n; ++k) {
    const Vec3 r = g.read(Vec3(0.1, -0.2, 0.3)) - Vec3(0.1, -0.2, 0.3) - g.bias();
    for (int i = 0; i < 3; ++i) noise[i].add(r[i]);
  }
  CHECK(g.bias().norm() > 0.0);
  for (int i = 0; i < 3; ++i) {
    INFO("axis " << i << ": mean " << noise[i].mean() << ", sd " << noise[i].sd());
    CHECK(mean_is_zero(noise[i], p.sigma_rad_s));  // the bias is constant: all of the offset is bias()
    CHECK(spread_is(noise[i], p.sigma_rad_s));
  }
  // Another agent's gyro has another bias.
  Gyro h(p, sensor_seed(1, 4, -1));
  CHECK((h.bias() - g.bias()).norm() > 1e-6);
}

TEST_CASE("Gyro: the biases of 2000 agents have zero mean and bias_sigma and refuse a sigma 20 % off", "[sensor]") {
  // One bias per agent: its sigma shows only across agents. 2000 agents, 6000 axes: the mean's
  // bound is 5 / sqrt(6000) = 0.065 bias_sigma, the spread's 5 / sqrt(11998) = 4.6 %, so a
  // bias_sigma 20 % off is 4 bounds out.
  GyroParams p;
  p.sigma_rad_s = 0.01;
  p.bias_sigma_rad_s = 0.002;
  const Moments b = gyro_biases(p, 2000);
  INFO("bias: mean " << b.mean() << ", sd " << b.sd() << " against bias_sigma " << p.bias_sigma_rad_s);
  CHECK(b.n() == 6000);
  CHECK(mean_is_zero(b, p.bias_sigma_rad_s));
  CHECK(spread_is(b, p.bias_sigma_rad_s));
  // Judged against a bias_sigma 20 % off either way, the same biases fail.
  CHECK_FALSE(spread_is(b, 1.2 * p.bias_sigma_rad_s));
  CHECK_FALSE(spread_is(b, 0.8 * p.bias_sigma_rad_s));
  // The white noise does not enter the bias: drawn with another sigma, the same biases.
  GyroParams quiet = p;
  quiet.sigma_rad_s = 0.0;
  CHECK(gyro_biases(quiet, 2000).sd() == b.sd());
}

TEST_CASE("square_sensors.yaml: every phase within the stated bound with the gyro bias setting the attitude's and the run its seed's", "[sensor][simulation]") {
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
