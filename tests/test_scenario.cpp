// Scenario loading: every shipped file loads, and every inconsistency is refused with an error
// naming the file, the field and the reason.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "bsw/scenario.hpp"

using namespace bsw;

namespace {

std::string read(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

const std::string kDir = std::string(BSW_SOURCE_DIR) + "/scenarios/";

/// square.yaml with `from` replaced by `to` (which must be present).
std::string square_with(const std::string& from, const std::string& to) {
  std::string s = read(kDir + "square.yaml");
  const size_t at = s.find(from);
  REQUIRE(at != std::string::npos);
  return s.replace(at, from.size(), to);
}

/// Parsing must fail, and the message must contain each fragment.
void refused(const std::string& text, std::initializer_list<const char*> fragments) {
  try {
    (void)parse_scenario(text, "bad.yaml");
    FAIL("the scenario was accepted");
  } catch (const ScenarioError& e) {
    const std::string msg = e.what();
    INFO(msg);
    CHECK(msg.rfind("bad.yaml: ", 0) == 0);
    for (const char* f : fragments) CHECK(msg.find(f) != std::string::npos);
  }
}

const char* kK4Matrix = "adjacency:\n  matrix: [[0, 1, 1, 1], [1, 0, 1, 1], [1, 1, 0, 1], [1, 1, 1, 0]]\n";

}  // namespace

TEST_CASE("Every shipped scenario loads and passes its structural checks", "[scenario]") {
  int count = 0;
  for (const auto& entry : std::filesystem::directory_iterator(kDir)) {
    if (entry.path().extension() != ".yaml") continue;
    INFO(entry.path());
    const Scenario s = load_scenario(entry.path().string());
    CHECK(s.checks.rigidity.rigid);
    CHECK(s.checks.unique);
    CHECK(s.checks.ff_lag_s < 0.25 * s.checks.ff_lag_limit_s);
    ++count;
  }
  CHECK(count >= 5);
}

TEST_CASE("square.yaml has Table 1's parameters and the times of Section 4", "[scenario]") {
  const Scenario s = load_scenario(kDir + "square.yaml");
  REQUIRE(s.agents.size() == 4);
  CHECK(s.graph.edges().size() == 6);
  CHECK(s.formation.kp == 0.5);
  CHECK(s.formation.kv == 2.0);
  CHECK(s.sync.kq == 1.0);
  CHECK(s.sync.kw == 10.0);
  CHECK(s.agents[0].airframe.mass_kg == 0.8);
  CHECK(s.agents[0].airframe.inertia(0, 0) == 1.0);
  CHECK(s.agents[0].airframe.inertia(1, 1) == 0.1);
  CHECK(s.agents[0].airframe.inertia(2, 2) == 0.9);
  CHECK(s.checks.rigidity.rank == 8);
  CHECK((s.shape_W0[2] - Vec3(0, 0, 1)).norm() < 1e-12);
  CHECK((s.shape_W0[3] - Vec3(1, 0, 1)).norm() < 1e-12);
  CHECK(s.duration_s >= 210.0);
  // The paper's J breaks the rigid-body triangle inequality: a warning, not a refusal.
  CHECK_FALSE(s.warnings.empty());
  // Phases are contiguous and the turn leaves at least 30 s to settle.
  const auto& ph = s.schedule.phases;
  REQUIRE(ph.size() == 5);
  for (size_t k = 0; k + 1 < ph.size(); ++k) CHECK(ph[k].t_end == ph[k + 1].t_start);
  CHECK(ph[1].t_start == 40.0);
  CHECK(ph[2].t_start == 80.0);
  CHECK(ph[3].t_start == 100.0);
  CHECK(ph[3].t_start + ph[3].altitude->duration == 110.0);
  CHECK(ph[4].t_start == 150.0);
  CHECK(ph[4].t_start + ph[4].heading->duration == 180.0);
  CHECK(ph[4].t_end - 180.0 >= 30.0);
  // Initial states: at rest, level, same heading, within +-2 m of the targets; seeded.
  const auto x = initial_states(s);
  const auto x2 = initial_states(s);
  for (size_t i = 0; i < 4; ++i) {
    CHECK(x[i].v_W == Vec3::Zero());
    CHECK(x[i].q_WB.coeffs() == Quat::Identity().coeffs());
    CHECK((x[i].p_W - s.shape_W0[i]).cwiseAbs().maxCoeff() <= 2.0);
    CHECK(x[i].p_W == x2[i].p_W);
  }
}

TEST_CASE("square.yaml: the attitude synchronization check uses its graph (K4 with leaders 1 and 2)", "[scenario][theorem2]") {
  // L + D of K4 grounded at the two leaders with weight k_q(leaders) / k_q = 1: its smallest
  // eigenvalue is (5 - sqrt 17) / 2 (mode (a, a, b, b)); the slow root of s^2 + 10 mu s + mu / 2
  // is 0.050583581977586640538 1/s (mpmath), not the graph-free k_q / (2 k_w) = 0.05.
  const Scenario s = load_scenario(kDir + "square.yaml");
  CHECK(s.checks.sync_mu_min == Approx((5.0 - std::sqrt(17.0)) / 2.0).epsilon(1e-10));
  CHECK(s.checks.sync_slow_rate == Approx(0.050583581977586640538).epsilon(1e-9));
  // The fastest mode: (5 + sqrt 17) / 2 against 5 for (1, -1, 0, 0): lambda_max = 5.
  CHECK(s.checks.sync_lambda_max == Approx(5.0).epsilon(1e-8));
}

TEST_CASE("Golden initial states: the seeded draws are the same on every compiler", "[scenario][golden]") {
  // scenarios/README.md promises the same initial states on every machine. The values were printed
  // with %.17g from this build (gcc 12) and from clang 14 after the draws were sequenced one per
  // statement; before that, gcc evaluated Vec3(draw, draw, draw) right to left and clang left to
  // right, which swapped x and z. The tests/clang_build.sh CTest runs this case under clang.
  // Positions are bit-exact (IEEE + and * of SplitMix64's exact uniforms); attitudes go through
  // libm's log, cos and sin (Box-Muller, AngleAxis), so they get 1e-15 for a libm that rounds a
  // last bit differently. An order change moves values by tenths, not ulps.
  const std::vector<Vec3> p_golden{{1.5654596772847209, -1.568316992515153, 0.12659659325051775},
                                   {2.2243657539748547, 0.32354416599731595, -1.1362171705670798},
                                   {-1.0656538115993206, 1.1797111390040556, 0.40948221704061738},
                                   {1.3711674504749309, 1.1398096179262445, -0.19990769837491551}};
  // (w, x, y, z) of square_attitude.yaml's q_WB: 30 degrees of spread about a random axis.
  const std::vector<Quat> q_golden{
      {0.98798751634412452, -0.065407528668367715, -0.077629859312101077, 0.11651664123569823},
      {0.99343942288842257, -0.089207256399480836, -0.071510930435514083, -0.002522951652800599},
      {0.98548082499484912, -0.092802105092607431, -0.050244858414213139, 0.13300664291977318},
      {0.99200160833737172, 0.033968146847009953, 0.12146805350807771, 0.0049483363675608353}};
  const auto x = initial_states(load_scenario(kDir + "square.yaml"));
  REQUIRE(x.size() == 4);
  for (size_t i = 0; i < 4; ++i) {
    INFO("agent index " << i);
    CHECK(x[i].p_W.x() == p_golden[i].x());
    CHECK(x[i].p_W.y() == p_golden[i].y());
    CHECK(x[i].p_W.z() == p_golden[i].z());
    CHECK(x[i].q_WB.coeffs() == Quat::Identity().coeffs());
    CHECK(x[i].v_W == Vec3::Zero());
    CHECK(x[i].omega_B == Vec3::Zero());
  }
  // The same seed and ids: square_attitude.yaml draws the same positions, then the attitudes.
  const auto y = initial_states(load_scenario(kDir + "square_attitude.yaml"));
  REQUIRE(y.size() == 4);
  for (size_t i = 0; i < 4; ++i) {
    INFO("agent index " << i);
    CHECK(y[i].p_W == x[i].p_W);
    CHECK((y[i].q_WB.coeffs() - q_golden[i].coeffs()).cwiseAbs().maxCoeff() < 1e-15);
  }
}

TEST_CASE("square_attitude.yaml starts from random attitudes up to 30 degrees", "[scenario]") {
  const Scenario s = load_scenario(kDir + "square_attitude.yaml");
  double largest = 0.0;
  for (const auto& x : initial_states(s)) {
    const double angle = 2.0 * std::acos(std::min(1.0, std::abs(x.q_WB.w())));
    CHECK(angle <= 30.0 * M_PI / 180.0 + 1e-12);
    largest = std::max(largest, angle);
  }
  CHECK(largest > 10.0 * M_PI / 180.0);
}

TEST_CASE("Refused: asymmetric adjacency", "[scenario][refuse]") {
  refused(square_with("adjacency:\n  complete: 1.0", "adjacency:\n  matrix: [[0, 1, 1, 1], [2, 0, 1, 1], [1, 1, 0, 1], [1, 1, 1, 0]]"),
          {"adjacency.matrix[0][1]", "asymmetric"});
  refused(square_with("  complete: 1.0", "  edges: [[1, 2, 1.0], [2, 1, 0.5], [1, 3], [1, 4], [2, 3], [2, 4], [3, 4]]"),
          {"adjacency.edges[1]", "asymmetric"});
}

TEST_CASE("Refused: negative adjacency", "[scenario][refuse]") {
  refused(square_with("adjacency:\n  complete: 1.0", "adjacency:\n  matrix: [[0, 1, 1, 1], [1, 0, 1, 1], [1, 1, 0, -1], [1, 1, -1, 0]]"),
          {"adjacency.matrix[2][3]", "negative"});
  (void)kK4Matrix;
}

TEST_CASE("Refused: disconnected graph", "[scenario][refuse]") {
  std::string t = square_with("  complete: 1.0", "  edges: [[1, 2], [3, 4]]");
  refused(t, {"adjacency", "disconnected"});
}

TEST_CASE("Refused: non-unit bearing", "[scenario][refuse]") {
  refused(square_with("{from: 1, to: 3, g: [0.0, 0.0, 1.0]}", "{from: 1, to: 3, g: [0.0, 0.0, 1.1]}"),
          {"bearings[1].g", "not a unit vector"});
}

TEST_CASE("Refused: inconsistent bearings g*_ji != -g*_ij", "[scenario][refuse]") {
  refused(square_with("  - {from: 3, to: 4, g: [1.0, 0.0, 0.0]}", "  - {from: 3, to: 4, g: [1.0, 0.0, 0.0]}\n  - {from: 4, to: 3, g: [1.0, 0.0, 0.0]}"),
          {"bearings[6].g", "g*_ji must be -g*_ij"});
}

TEST_CASE("Refused: bearings that no configuration realises", "[scenario][refuse]") {
  refused(square_with("{from: 3, to: 4, g: [1.0, 0.0, 0.0]}", "{from: 3, to: 4, g: [0.6, 0.0, 0.8]}"),
          {"bearings", "no configuration realises them", "edge"});
}

TEST_CASE("Refused: target not unique given the leaders (B_FF singular)", "[scenario][refuse]") {
  // The square's four sides without diagonals: the followers can slide along z.
  std::string t = square_with("  complete: 1.0", "  edges: [[1, 2], [2, 4], [4, 3], [3, 1]]");
  t = t.substr(0, t.find("bearings:")) +
      "bearings:\n  - {from: 1, to: 2, g: [1, 0, 0]}\n  - {from: 1, to: 3, g: [0, 0, 1]}\n"
      "  - {from: 2, to: 4, g: [0, 0, 1]}\n  - {from: 3, to: 4, g: [1, 0, 0]}\n" + t.substr(t.find("schedule:"));
  refused(t, {"not unique given the leaders", "B_FF is singular"});
}

TEST_CASE("Refused: a follower with a singular xi_i (collinear bearings)", "[scenario][refuse]") {
  std::string t = square_with("  complete: 1.0", "  edges: [[1, 2], [1, 3], [1, 4], [2, 4]]");
  t = t.substr(0, t.find("bearings:")) +
      "bearings:\n  - {from: 1, to: 2, g: [1, 0, 0]}\n  - {from: 1, to: 3, g: [0, 0, 1]}\n"
      "  - {from: 1, to: 4, g: [0.7071067811865476, 0, 0.7071067811865476]}\n  - {from: 2, to: 4, g: [0, 0, 1]}\n" +
      t.substr(t.find("schedule:"));
  refused(t, {"agents[2]", "follower 3", "singular xi_i", "collinear"});
}

TEST_CASE("Refused: inertia not positive definite or mass not positive", "[scenario][refuse]") {
  refused(square_with("  - {id: 3, role: follower}", "  - {id: 3, role: follower, inertia: [[1, 0, 0], [0, -1, 0], [0, 0, 1]]}"),
          {"agents[2].inertia", "not positive definite"});
  refused(square_with("  - {id: 3, role: follower}", "  - {id: 3, role: follower, inertia: [[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]}"),
          {"agents[2].inertia", "not symmetric"});
  refused(square_with("  mass: 0.80", "  mass: 0.0"), {"defaults.mass", "must be positive"});
  refused(square_with("  - {id: 4, role: follower}", "  - {id: 4, role: follower, mass: -1}"), {"agents[3].mass", "must be positive"});
}

TEST_CASE("Refused: duplicate and unknown ids", "[scenario][refuse]") {
  refused(square_with("  - {id: 4, role: follower}", "  - {id: 3, role: follower}"), {"agents[3].id", "duplicate id 3"});
  refused(square_with("{from: 3, to: 4, g:", "{from: 3, to: 9, g:"), {"bearings[5].to", "unknown agent id 9"});
  refused(square_with("  complete: 1.0", "  edges: [[1, 2], [1, 3], [1, 4], [2, 3], [2, 4], [3, 7]]"),
          {"adjacency.edges[5][1]", "unknown agent id 7"});
}

TEST_CASE("Refused: unknown keys", "[scenario][refuse]") {
  refused(square_with("seed: 2022", "seed: 2022\nsead: 1"), {"sead", "unknown key"});
  refused(square_with("  - {id: 3, role: follower}", "  - {id: 3, role: follower, mas: 1.0}"), {"agents[2].mas", "unknown key"});
  refused(square_with("scale: {to: 0.5, duration: 5.0}", "scale: {to: 0.5, duraton: 5.0}"), {"schedule.phases[1].scale.duraton", "unknown key"});
  refused(square_with("formation: {kp: 0.5, kv: 2.0}", "formation: {kp: 0.5, kd: 2.0}"), {"gains.formation.kd", "unknown key"});
}

TEST_CASE("Refused: schedule phases that overlap or are out of order", "[scenario][refuse]") {
  refused(square_with("{name: descent, t_start: 100.0, altitude: {delta: 2.0, duration: 10.0}}",
                      "{name: descent, t_start: 100.0, altitude: {delta: 2.0, duration: 60.0}}"),
          {"schedule.phases[3].altitude.duration", "overlaps the next phase"});
  refused(square_with("{name: scale_up, t_start: 80.0,", "{name: scale_up, t_start: 30.0,"),
          {"schedule.phases[2].t_start", "out of order"});
  refused(square_with("{name: scale_up, t_start: 80.0,", "{name: scale_down, t_start: 85.0,"),
          {"schedule.phases[2].name", "duplicate phase name"});
  refused(square_with("{name: rotation, t_start: 150.0,", "{name: rotation, t_start: 250.0,"),
          {"schedule.phases[4].t_start", "after the end of the run"});
}

TEST_CASE("Refused: other malformed input", "[scenario][refuse]") {
  refused("format_version: 1\nname: [unclosed\n", {"invalid YAML"});
  refused(square_with("format_version: 1", "format_version: 2"), {"format_version", "unsupported"});
  refused(square_with("duration: 210.0", "duration: soon"), {"duration", "expected a number"});
  refused(square_with("rates: {control_hz: 1000, integration_hz: 1000, log_hz: 100}", "rates: {control_hz: 1000, integration_hz: 1500, log_hz: 100}"),
          {"rates.integration_hz", "multiple"});
  refused(square_with("  - {id: 1, role: leader, target: [0.0, 0.0, 0.0]}", "  - {id: 1, role: leader}"), {"agents[0].target", "needs a target"});
  refused(square_with("  - {id: 1, role: leader,", "  - {id: 1, role: boss,"), {"agents[0].role", "unknown role"});
  CHECK_THROWS_WITH(load_scenario("/nonexistent/x.yaml"), Catch::Contains("/nonexistent/x.yaml: cannot open"));
}

TEST_CASE("Refused with a message and not an escaped yaml-cpp exception: what the fuzzer found", "[scenario][refuse][fuzz]") {
  // core.fuzz_scenario's first two findings: a list as a mapping key, a seed that is an integer
  // but not a uint64 (yaml-cpp's bad conversion used to leave the loader).
  refused(square_with("  - {id: 1, role: leader, target: [0.0, 0.0, 0.0]}", "  - {id: 1, role: leader, [0.0, 0.0, 1.0]}"),
          {"agents[0]", "a key must be a name"});
  refused(square_with("seed: 2022", "seed: 1e30"), {"seed", "expected an integer from 0 to 18446744073709551615"});
  refused(square_with("seed: 2022", "seed: 1.0e3"), {"seed", "written in digits"});
}

TEST_CASE("The feed-forward loop of (22): a lag beyond k_v / k_p is refused", "[scenario][refuse]") {
  // At 2 Hz the lag of the square's loop is 0.5 s / 0.25 = 2 s; with k_v = 0.5, k_p = 2 the limit
  // is 0.25 s.
  std::string t = square_with("rates: {control_hz: 1000, integration_hz: 1000, log_hz: 100}", "rates: {control_hz: 2, integration_hz: 1000, log_hz: 1}");
  t = t.replace(t.find("formation: {kp: 0.5, kv: 2.0}"), 29, "formation: {kp: 2.0, kv: 0.5}");
  refused(t, {"rates.control_hz", "feed-forward", "diverge"});
}

TEST_CASE("Refused: a control rate at which the held torque of (34) diverges", "[scenario][refuse]") {
  // K4 grounded at two leaders: lambda_max = 5, so h k_w lambda_max = 10 * 5 / 20 = 2.5 at 20 Hz.
  refused(square_with("rates: {control_hz: 1000, integration_hz: 1000, log_hz: 100}",
                      "rates: {control_hz: 20, integration_hz: 1000, log_hz: 10}"),
          {"rates.control_hz", "attitude synchronization (34) diverges", "lower gains.attitude.kw"});
  // At 50 Hz it is 1.0: accepted, with a warning that it rings.
  const Scenario s = parse_scenario(square_with("rates: {control_hz: 1000, integration_hz: 1000, log_hz: 100}",
                                                "rates: {control_hz: 50, integration_hz: 1000, log_hz: 10}"),
                                    "ok.yaml");
  CHECK(s.checks.sync_lambda_max == Approx(5.0).epsilon(1e-6));
  CHECK(s.checks.sync_zoh == Approx(1.0).epsilon(1e-6));
}
