// The in-process simulator on the shipped scenarios: the scenarios' thresholds, the attitude
// synchronization rate and the run folder format (determinism: across processes, tests/py).
#include <catch2/catch.hpp>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <thread>

#include "bsw/run_folder.hpp"
#include "bsw/run_policy.hpp"
#include "bsw/simulator.hpp"

using namespace bsw;
namespace fs = std::filesystem;

namespace {
const std::string kDir = std::string(BSW_SOURCE_DIR) + "/scenarios/";

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) out.push_back(cell);
  return out;
}
}  // namespace

TEST_CASE("square.yaml: every phase ends within the scenario's thresholds and the square really turns", "[simulation][square]") {
  const Scenario s = load_scenario(kDir + "square.yaml");
  Simulation sim(s);
  double leader_gap_scaled = 0.0;
  while (sim.tick() < 60000) sim.step();
  leader_gap_scaled = (sim.states()[1].p_W - sim.states()[0].p_W).norm();
  const RunSummary r = simulate(s, {});
  REQUIRE(r.phases.size() == 5);
  for (const auto& p : r.phases) INFO(p.name << ": bearing " << p.max_bearing_error_end << ", attitude " << p.max_attitude_error_end);
  // Acquisition, scaling and descent end below 1e-3 (an independent model: ~4e-5, <1e-5, <1e-5).
  CHECK(r.phases[0].max_bearing_error_end < 1e-4);
  CHECK(r.phases[1].max_bearing_error_end < 1e-5);
  CHECK(r.phases[2].max_bearing_error_end < 1e-5);
  CHECK(r.phases[3].max_bearing_error_end < 1e-5);
  // The rotation phase ends 30 s after the turn stops below 1e-2; the run ends with attitudes
  // agreeing below 1e-2 (an independent model gives about 3e-3).
  CHECK(r.phases[4].max_bearing_error_end < 1e-2);
  CHECK(r.final.max_attitude_error_end < 1e-2);
  CHECK(r.final.max_bearing_error_end > 1e-4);  // the turn's lag is real: not trivially zero
  CHECK(r.pass());
  // square.yaml's Case 2 halves the leaders' distance; its Case 4 turns the leaders' bearing from +x
  // to +y (both sizes are the scenario's choice, not the paper's).
  CHECK(leader_gap_scaled == Approx(0.5).epsilon(1e-4));
}

TEST_CASE("square.yaml: the formation frame rotates the square by 90 degrees", "[simulation][square]") {
  const Scenario s = load_scenario(kDir + "square.yaml");
  Simulation sim(s);
  while (sim.time() < s.duration_s - 1e-9) sim.step();
  const auto& x = sim.states();
  const Vec3 g12 = (x[1].p_W - x[0].p_W).normalized();
  const Vec3 g13 = (x[2].p_W - x[0].p_W).normalized();
  CHECK((g12 - Vec3(0, 1, 0)).norm() < 1e-2);
  CHECK((g13 - Vec3(0, 0, 1)).norm() < 1e-2);
  for (const auto& a : x) CHECK(std::abs(yaw_of(a.q_WB) - M_PI / 2) < 1e-2);
}

TEST_CASE("square_attitude.yaml: relative attitudes decay at about k_q / (2 k_w) = 0.05 1/s", "[simulation][theorem2]") {
  const Scenario s = load_scenario(kDir + "square_attitude.yaml");
  Simulation sim(s);
  const auto max_att = [&] {
    double m = 0.0;
    for (const auto& e : sim.errors()) m = std::max(m, e.attitude);
    return m;
  };
  const double e0 = max_att();
  double e20 = 0.0, e100 = 0.0;
  while (sim.tick() < 100000) {
    sim.step();
    if (sim.tick() == 20000) e20 = max_att();
  }
  e100 = max_att();
  const double rate = -std::log(e100 / e20) / 80.0;
  const double expected = s.sync.kq / (2.0 * s.sync.kw);
  INFO("max attitude error: " << e0 << " at 0 s, " << e20 << " at 20 s, " << e100 << " at 100 s; rate " << rate);
  CHECK(e0 > 0.1);
  CHECK(rate == Approx(expected).epsilon(0.03));
  CHECK(s.checks.sync_slow_rate == Approx(expected).epsilon(0.02));
}

// Determinism is tested across two processes, not two simulators in one: tests/py/test_determinism.py.

TEST_CASE("Run folder: columns and sample counts and full-precision numbers and the summary", "[simulation][runfolder]") {
  const Scenario s = load_scenario(kDir + "square.yaml");
  const fs::path dir = fs::temp_directory_path() / ("bsw_runfolder_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  SimOptions opt;
  opt.out_dir = dir.string();
  opt.duration_s = 2.0;
  opt.log_hz = 50.0;
  const RunSummary r = simulate(s, opt);
  for (const char* f : {"agents.csv", "edges.csv", "summary.json", "scenario.yaml"}) REQUIRE(fs::exists(dir / f));

  std::ifstream agents(dir / "agents.csv");
  std::string line;
  std::getline(agents, line);
  CHECK(line == "t,agent,role,px,py,pz,vx,vy,vz,qw,qx,qy,qz,wx,wy,wz,position_error");
  std::vector<std::vector<std::string>> rows;
  std::vector<std::string> raw;
  while (std::getline(agents, line)) rows.push_back(split(line)), raw.push_back(line);
  CHECK(rows.size() == 101 * 4);  // 0, 0.02, ..., 2.0 s
  // The last rows are the states at 2.0 s, and the text reads back to exactly the same doubles.
  Simulation sim(s);
  while (sim.tick() < 2000) sim.step();
  // delta_i against the followers' unique targets given the leaders, in the desired frame.
  const TargetSolver solver(s.graph, s.edge_bearings_F, s.leader_mask());
  const Quat q_DW = sim.desired_orientation().conjugate();
  std::vector<Vec3> target(4);
  for (size_t i = 0; i < 4; ++i) target[i] = q_DW * sim.states()[i].p_W;
  solver.solve(target);
  for (size_t i = 0; i < 4; ++i) {
    const auto& row = rows[rows.size() - 4 + i];
    if (i < 2) {
      REQUIRE(row.size() == 16);  // a leader's position_error is empty (undefined)
      CHECK(raw[raw.size() - 4 + i].back() == ',');
    } else {
      REQUIRE(row.size() == 17);
      const double delta = (q_DW * sim.states()[i].p_W - target[i]).norm();
      CHECK(std::strtod(row[16].c_str(), nullptr) == delta);
      CHECK(delta > 1e-3);  // 2 s into the acquisition from random positions: not there yet
    }
    CHECK(std::strtod(row[0].c_str(), nullptr) == 2.0);
    CHECK(std::stoi(row[1]) == s.agents[i].id);
    CHECK(row[2] == (i < 2 ? "leader" : "follower"));
    const auto& x = sim.states()[i];
    const double expect[] = {x.p_W.x(), x.p_W.y(), x.p_W.z(), x.v_W.x(), x.v_W.y(), x.v_W.z(), x.q_WB.w(),
                             x.q_WB.x(), x.q_WB.y(), x.q_WB.z(), x.omega_B.x(), x.omega_B.y(), x.omega_B.z()};
    for (size_t c = 0; c < 13; ++c) CHECK(std::strtod(row[3 + c].c_str(), nullptr) == expect[c]);
  }
  std::ifstream edges(dir / "edges.csv");
  std::getline(edges, line);
  CHECK(line == "t,i,j,bearing_error,attitude_error");
  int edge_rows = 0;
  while (std::getline(edges, line)) {
    const auto row = split(line);
    REQUIRE(row.size() == 5);
    CHECK(std::stoi(row[1]) < std::stoi(row[2]));
    ++edge_rows;
  }
  CHECK(edge_rows == 101 * 6);
  std::stringstream summary;
  summary << std::ifstream(dir / "summary.json").rdbuf();
  const std::string j = summary.str();
  for (const char* key : {"\"format_version\": 9", "\"rejected\": {\"non_finite\": 0,", "\"scenario\": \"square\"", "\"phases\"", "\"max_bearing_error_end\"",
                          "\"max_attitude_error_end\"", "\"final\"", "\"infinitesimally_rigid\": true", "\"unique\": true",
                          "\"threshold_bearing_error\"", "\"pass\"",
                          "\"leaders\": [1, 2]", "\"duration\": 2,", "\"log_hz\": 50}", "{\"i\": 3, \"j\": 4, \"weight\": 1, \"g_F\": [1, 0, 0]}",
                          // The resolved scenario: square.yaml's own duration and rates, Table 1's gains, the
                          // 90 degree turn in radians.
                          "\"resolved_scenario\": {", "\"seed\": 2022, \"duration\": 210,",
                          "\"rates\": {\"control_hz\": 1000, \"integration_hz\": 1000, \"log_hz\": 100}",
                          "\"formation\": {\"kp\": 0.5, \"kv\": 2, \"accel_feedforward\": 1, \"rotating_frame\": false}, \"attitude\": {\"kq\": 1, \"kw\": 10, \"accel_feedforward\": 0}",
                          "{\"kind\": \"heading\", \"t_start\": 150, \"duration\": 30, \"delta_rad\": 1.5707963267948966}",
                          "\"path\": null,"}) {
    INFO(key);
    CHECK(j.find(key) != std::string::npos);
  }
  // Phases after 2 s were not reached: null, and the run's pass covers what was reached.
  CHECK(r.phases[1].measured == false);
  CHECK(j.find("\"pass\": null") != std::string::npos);
  std::stringstream copy;
  copy << std::ifstream(dir / "scenario.yaml").rdbuf();
  CHECK(copy.str() == s.source_text);
  fs::remove_all(dir);
}

TEST_CASE("Run folder: flush() puts every row logged so far in the CSVs and the files end the same as without it", "[simulation][runfolder]") {
  const Scenario s = load_scenario(kDir + "square.yaml");
  const fs::path base = fs::temp_directory_path() / ("bsw_flush_" + std::to_string(::getpid()));
  fs::remove_all(base);
  const auto lines = [](const fs::path& f) {
    std::ifstream in(f);
    return static_cast<int>(std::count(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>(), '\n'));
  };
  const auto text = [](const fs::path& f) {
    std::stringstream ss;
    ss << std::ifstream(f).rdbuf();
    return ss.str();
  };
  const std::vector<EdgeError> errors(s.graph.edges().size(), EdgeError{1e-3, 2e-3});
  std::vector<RigidBodyState> x(4);
  const RunSummary summary = make_summary(s, "test", 1.0, 100.0);
  for (const bool flushed : {false, true}) {
    const fs::path dir = base / (flushed ? "flushed" : "plain");
    RunFolderWriter w(dir.string(), s);
    for (int k = 0; k < 50; ++k) {
      for (size_t i = 0; i < 4; ++i) x[i].p_W = Vec3(static_cast<double>(i), 0.01 * k, 1.0);
      w.log(0.01 * k, x, Quat::Identity(), errors);
    }
    // 50 samples are far from the 1 MiB a file keeps in memory: at most the header is out.
    CHECK(lines(dir / "agents.csv") <= 1);
    if (flushed) {
      w.flush();
      // The background thread writes them soon (at most 10 s here, on a loaded machine).
      for (int wait = 0; wait < 1000 && (lines(dir / "agents.csv") < 201 || lines(dir / "edges.csv") < 301); ++wait) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
      CHECK(lines(dir / "agents.csv") == 1 + 50 * 4);
      CHECK(lines(dir / "edges.csv") == 1 + 50 * 6);
    }
    for (int k = 50; k <= 100; ++k) w.log(0.01 * k, x, Quat::Identity(), errors);
    w.finish(summary);
  }
  CHECK(lines(base / "plain" / "agents.csv") == 1 + 101 * 4);
  CHECK(text(base / "flushed" / "agents.csv") == text(base / "plain" / "agents.csv"));
  CHECK(text(base / "flushed" / "edges.csv") == text(base / "plain" / "edges.csv"));
  fs::remove_all(base);
}

TEST_CASE("A diverged (NaN) error fails its phase instead of reading as zero", "[simulation][runfolder]") {
  CHECK(std::isnan(max_keep_nan(0.0, std::nan(""))));
  CHECK(std::isnan(max_keep_nan(std::nan(""), 1.0)));
  CHECK(max_keep_nan(0.5, 0.25) == 0.5);
  CHECK(max_keep_nan(0.25, 0.5) == 0.5);
  // GIVEN a square whose agent 4 has a NaN position at the run's last tick
  const Scenario s = load_scenario(kDir + "square.yaml");
  const TickSchedule ticks(s, 1.0, s.rates.log_hz);
  RunRecorder rec(s, ticks, "test", nullptr);
  std::vector<RigidBodyState> x = initial_states(s);
  x[3].p_W.x() = std::nan("");
  // WHEN the run policy records it as the last sample
  rec.record(ticks.end(), x, Quat::Identity(), nullptr, true);
  const RunSummary& r = rec.finish(Outcome::completed, 0.0);
  // THEN the final entry holds the NaN and fails
  REQUIRE(r.final.measured);
  CHECK(std::isnan(r.final.max_bearing_error_end));
  CHECK_FALSE(r.final.pass());
  CHECK_FALSE(r.pass());
}
