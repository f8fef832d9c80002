// The structural analysis (bsw/analysis.hpp) apart from the loader: the numbers it gives for
// square.yaml against values computed here another way, its formulas on their own, and which of
// its results refuse a scenario and which only warn.
#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>
#include <sstream>

#include <Eigen/Eigenvalues>

#include "bsw/analysis.hpp"
#include "bsw/scenario.hpp"

using namespace bsw;

namespace {

const std::string kSquare = std::string(BSW_SOURCE_DIR) + "/scenarios/square.yaml";

std::string read(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::string square_with(const std::string& from, const std::string& to) {
  std::string s = read(kSquare);
  const size_t at = s.find(from);
  REQUIRE(at != std::string::npos);
  return s.replace(at, from.size(), to);
}

/// The smallest nu of B_FF x = nu Xi x, dense: B_FF and Xi = blockdiag(xi_i) assembled here from
/// the projections of the desired bearings, not through bearing.hpp's sparse solver.
double dense_nu_min(const Scenario& s) {
  std::vector<int> f;  // follower index -> agent index
  for (size_t i = 0; i < s.agents.size(); ++i) {
    if (s.agents[i].role == Role::follower) f.push_back(static_cast<int>(i));
  }
  const int m = static_cast<int>(f.size());
  const auto slot = [&](int agent) {
    for (int k = 0; k < m; ++k) {
      if (f[static_cast<size_t>(k)] == agent) return k;
    }
    return -1;
  };
  Eigen::MatrixXd b = Eigen::MatrixXd::Zero(3 * m, 3 * m), xi = Eigen::MatrixXd::Zero(3 * m, 3 * m);
  for (size_t e = 0; e < s.graph.edges().size(); ++e) {
    const Edge& ed = s.graph.edges()[e];
    const Vec3 g = s.edge_bearings_F[e];
    const Mat3 p = ed.weight * (Mat3::Identity() - g * g.transpose());
    const int a = slot(ed.i), c = slot(ed.j);
    for (const int k : {a, c}) {
      if (k < 0) continue;
      b.block<3, 3>(3 * k, 3 * k) += p;
      xi.block<3, 3>(3 * k, 3 * k) += p;
    }
    if (a >= 0 && c >= 0) {
      b.block<3, 3>(3 * a, 3 * c) -= p;
      b.block<3, 3>(3 * c, 3 * a) -= p;
    }
  }
  Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> es(b, xi, Eigen::EigenvaluesOnly);
  return es.eigenvalues()(0);
}

}  // namespace

TEST_CASE("analyse(square.yaml): the numbers each against its own computation", "[analysis]") {
  // GIVEN square.yaml as the loader alone reads it: no checks yet.
  const Scenario parsed = read_scenario(read(kSquare), "square.yaml");
  CHECK(parsed.shape_W0.empty());
  CHECK(parsed.checks.ff_lag_s == 0.0);
  // WHEN it is analysed
  const Analysis a = analyse(parsed);
  REQUIRE(a.ok());
  const ScenarioChecks& c = a.checks;
  // THEN: the file's numbers (square.yaml: control_hz 1000, formation kp 0.5 kv 2.0, attitude
  // kq 1.0 kw 10.0, no accel_feedforward: 1).
  REQUIRE(parsed.rates.control_hz == 1000.0);
  REQUIRE(parsed.formation.kp == 0.5);
  REQUIRE(parsed.formation.kv == 2.0);
  REQUIRE(parsed.formation.accel_feedforward == 1.0);
  // The feed-forward loop of (22): nu_min of the dense generalised problem (0.25 exactly for
  // Case 1's bearings), lag h / nu_min, limit k_v / k_p.
  const double nu = dense_nu_min(parsed);
  CHECK(nu == Approx(0.25).epsilon(1e-12));
  CHECK(c.ff_nu_min == Approx(nu).epsilon(1e-9));
  CHECK(c.ff_lag_s == Approx(1.0 / (1000.0 * nu)).epsilon(1e-9));
  CHECK(c.ff_lag_s == Approx(0.004).epsilon(1e-9));
  CHECK(c.ff_lag_limit_s == 2.0 / 0.5);
  // Uniqueness, and the target it gives: the 1 m square in the xz plane (z down) under leaders 1
  // at the origin and 2 at x = 1.
  CHECK(c.unique);
  CHECK(c.b_ff_min_pivot_ratio > 0.1);
  REQUIRE(a.shape_F.size() == 4);
  CHECK((a.shape_F[0] - Vec3(0, 0, 0)).norm() < 1e-12);
  CHECK((a.shape_F[1] - Vec3(1, 0, 0)).norm() < 1e-12);
  CHECK((a.shape_F[2] - Vec3(0, 0, 1)).norm() < 1e-12);
  CHECK((a.shape_F[3] - Vec3(1, 0, 1)).norm() < 1e-12);
  // Rigidity: rank 3n - 4 = 8 for n = 4.
  CHECK(c.rigidity.rigid);
  CHECK(c.rigidity.rank == 8);
  CHECK(c.rigidity.expected_rank == 8);
  // Attitude sync on K4 grounded at the leaders with weight 1: mu_min = (5 - sqrt 17) / 2,
  // lambda_max = 5, the slow root of s^2 + k_w mu s + k_q mu / 2, zoh = h k_w lambda_max = 0.05.
  const double mu = (5.0 - std::sqrt(17.0)) / 2.0;
  CHECK(c.sync_mu_min == Approx(mu).epsilon(1e-10));
  CHECK(c.sync_slow_rate == Approx(0.5 * (10.0 * mu - std::sqrt(100.0 * mu * mu - 2.0 * mu))).epsilon(1e-9));
  CHECK(c.sync_lambda_max == Approx(5.0).epsilon(1e-8));
  CHECK(c.sync_zoh == Approx(1e-3 * 10.0 * 5.0).epsilon(1e-8));
  // No warning of the analysis (the inertia warning is the loader's).
  CHECK(a.warnings.empty());
  CHECK(parsed.warnings.size() == 1);
}

TEST_CASE("load_scenario = the loader then the analysis: the same checks and target", "[analysis]") {
  const Scenario loaded = load_scenario(kSquare);
  const Analysis a = analyse(read_scenario(read(kSquare), kSquare));
  CHECK(loaded.checks.ff_lag_s == a.checks.ff_lag_s);
  CHECK(loaded.checks.ff_nu_min == a.checks.ff_nu_min);
  CHECK(loaded.checks.sync_zoh == a.checks.sync_zoh);
  CHECK(loaded.checks.rigidity.rank == a.checks.rigidity.rank);
  REQUIRE(loaded.shape_W0.size() == a.shape_F.size());
  for (size_t i = 0; i < a.shape_F.size(); ++i) CHECK(loaded.shape_W0[i] == a.shape_F[i]);
  CHECK(loaded.schedule.origin_W == loaded.shape_W0[static_cast<size_t>(loaded.anchor)]);
}

TEST_CASE("The feed-forward lag with accel_feedforward below 1: h / (1 - gamma (1 - nu_min))", "[analysis]") {
  // gamma = 0.5 on the square: 1e-3 / (1 - 0.5 * 0.75) = 1.6e-3 s, not h / nu_min = 4e-3 s.
  const Analysis a = analyse(read_scenario(square_with("formation: {kp: 0.5, kv: 2.0}",
                                                       "formation: {kp: 0.5, kv: 2.0, accel_feedforward: 0.5}"), "ff.yaml"));
  REQUIRE(a.ok());
  CHECK(a.checks.ff_lag_s == Approx(1e-3 / (1.0 - 0.5 * 0.75)).epsilon(1e-9));
}

TEST_CASE("feedforward_check and attitude_sync_check on their own", "[analysis]") {
  FormationGains g;
  g.kp = 2.0;
  g.kv = 0.5;
  const FeedforwardCheck ok = feedforward_check(0.5, g, 100.0);
  CHECK(ok.lag_s == Approx(0.02).epsilon(1e-12));
  CHECK(ok.limit_s == 0.25);
  CHECK_FALSE(ok.diverges());
  const FeedforwardCheck slow = feedforward_check(0.5, g, 4.0);  // 0.25 s / 0.5 = 0.5 s > 0.25 s
  CHECK(slow.lag_s == Approx(0.5).epsilon(1e-12));
  CHECK(slow.diverges());
  // A path 0 - 1 - 2 grounded at agent 0 with weight k_q(leader) / k_q = 2: L + D =
  // [[3, -1, 0], [-1, 2, -1], [0, -1, 1]], its eigenvalues computed densely here.
  const Graph path(3, {{0, 1, 1.0}, {1, 2, 1.0}});
  AttitudeGains sync, lead;
  sync.kq = 1.0;
  sync.kw = 4.0;
  lead.kq = 2.0;
  lead.kw = 4.0;
  Eigen::Matrix3d l;
  l << 3, -1, 0, -1, 2, -1, 0, -1, 1;
  const Eigen::Vector3d ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(l).eigenvalues();
  const AttitudeSyncCheck c = attitude_sync_check(path, {true, false, false}, sync, lead, 50.0);
  CHECK(c.mu_min == Approx(ev(0)).epsilon(1e-9));
  CHECK(c.lambda_max == Approx(ev(2)).epsilon(1e-8));
  CHECK(c.zoh == Approx(4.0 * ev(2) / 50.0).epsilon(1e-8));
  CHECK(c.slow_rate == Approx(attitude_sync_slow_rate(1.0, 4.0, ev(0))).epsilon(1e-9));
}

TEST_CASE("Errors refuse and warnings do not: every error in check order and loading names the first", "[analysis]") {
  // At 2 Hz with k_p = 2, k_v = 0.5 both the feed-forward lag (2 s > 0.25 s) and the held torque
  // (h k_w lambda_max = 0.5 * 10 * 5 = 25) diverge: two errors, the lag first.
  std::string t = square_with("rates: {control_hz: 1000, integration_hz: 1000, log_hz: 100}",
                              "rates: {control_hz: 2, integration_hz: 1000, log_hz: 1}");
  t = t.replace(t.find("formation: {kp: 0.5, kv: 2.0}"), 29, "formation: {kp: 2.0, kv: 0.5}");
  const Analysis a = analyse(read_scenario(t, "bad.yaml"));
  REQUIRE(a.errors.size() == 2);
  CHECK(a.errors[0].field == "rates.control_hz");
  CHECK(a.errors[0].reason.find("feed-forward of law (22) lags 2.000000 s") != std::string::npos);
  CHECK(a.errors[1].reason.find("attitude synchronization (34) diverges") != std::string::npos);
  try {
    (void)parse_scenario(t, "bad.yaml");
    FAIL("accepted");
  } catch (const ScenarioError& e) {
    CHECK(std::string(e.what()) == "bad.yaml: " + a.errors[0].field + ": " + a.errors[0].reason);
  }
  // At 40 Hz the held torque rings (h k_w lambda_max = 1.25): a warning, and the scenario loads.
  const Analysis ring = analyse(read_scenario(square_with("rates: {control_hz: 1000, integration_hz: 1000, log_hz: 100}",
                                                          "rates: {control_hz: 40, integration_hz: 1000, log_hz: 10}"), "ok.yaml"));
  CHECK(ring.ok());
  REQUIRE(ring.warnings.size() == 1);
  CHECK(ring.warnings[0].find("oscillates at this control rate (h k_omega lambda_max = 1.25") != std::string::npos);
}

TEST_CASE("The analysis refuses what the loader cannot see: a follower target the bearings contradict", "[analysis]") {
  // The loader accepts a follower's own target; only the solved shape shows it is 0.5 m off.
  const std::string t = square_with("  - {id: 3, role: follower}", "  - {id: 3, role: follower, target: [0.0, 0.0, 1.5]}");
  const Scenario parsed = read_scenario(t, "bad.yaml");
  REQUIRE(parsed.agents[2].target_F);
  const Analysis a = analyse(parsed);
  REQUIRE(a.errors.size() == 1);
  CHECK(a.errors[0].field == "agents[2].target");
  CHECK(a.errors[0].reason == "inconsistent with the bearings and the leaders' targets");
}
