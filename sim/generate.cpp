// bsw_generate: writes a scenario file for a large 3D lattice formation of any N, with a
// k-nearest-neighbour graph that is infinitesimally bearing rigid, and leaders chosen so that the
// feed-forward loop of law (22) stays well inside its stability limit at the chosen control rate.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <numeric>
#include <set>
#include <sstream>
#include <string>

#include <CLI/CLI.hpp>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "bsw/analysis.hpp"
#include "bsw/bearing.hpp"
#include "bsw/process.hpp"
#include "bsw/rng.hpp"
#include "bsw/run_folder.hpp"
#include "bsw/scenario.hpp"

namespace {

struct Config {
  int n = 64;
  int k = 6;
  double spacing = 1.0;
  double jitter = 0.15;
  int leaders = 0;  // 0: automatic
  double margin = 0.25;
  double control_hz = 1000.0;
  double log_hz = 1.0;
  double duration = 150.0;
  std::uint64_t seed = 1;
  std::string dynamics = "double_integrator";
  std::string path = "straight";
  std::string name;
  std::string out;
};

std::vector<bsw::Vec3> lattice(const Config& c) {
  const int nx = static_cast<int>(std::ceil(std::cbrt(static_cast<double>(c.n)) - 1e-9));
  const int ny = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(c.n) / nx) - 1e-9));
  bsw::SplitMix64 rng(c.seed, 0xA11CE);
  std::vector<bsw::Vec3> p;
  for (int iz = 0; static_cast<int>(p.size()) < c.n; ++iz) {
    for (int iy = 0; iy < ny && static_cast<int>(p.size()) < c.n; ++iy) {
      for (int ix = 0; ix < nx && static_cast<int>(p.size()) < c.n; ++ix) {
        // One draw per statement: argument evaluation order is unspecified (compiler-dependent).
        const double jx = rng.uniform(-1, 1);
        const double jy = rng.uniform(-1, 1);
        const double jz = rng.uniform(-1, 1);
        const bsw::Vec3 j(jx, jy, jz);
        p.push_back(c.spacing * (bsw::Vec3(ix, iy, iz) + c.jitter * j));
      }
    }
  }
  return p;
}

std::vector<bsw::Edge> knn_edges(const std::vector<bsw::Vec3>& p, int k) {
  std::set<std::pair<int, int>> e;
  const int n = static_cast<int>(p.size());
  std::vector<int> idx(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    std::iota(idx.begin(), idx.end(), 0);
    const int kk = std::min(k + 1, n);
    std::partial_sort(idx.begin(), idx.begin() + kk, idx.end(), [&](int a, int b) {
      const double da = (p[static_cast<size_t>(a)] - p[static_cast<size_t>(i)]).squaredNorm();
      const double db = (p[static_cast<size_t>(b)] - p[static_cast<size_t>(i)]).squaredNorm();
      return da < db || (da == db && a < b);
    });
    for (int m = 0; m < kk; ++m) {
      const int j = idx[static_cast<size_t>(m)];
      if (j != i) e.insert({std::min(i, j), std::max(i, j)});
    }
  }
  std::vector<bsw::Edge> out;
  for (const auto& [i, j] : e) out.push_back({i, j, 1.0});
  return out;
}

/// Farthest-point sampling from the first point: leaders spread through the volume.
std::vector<bool> spread_leaders(const std::vector<bsw::Vec3>& p, int count) {
  const size_t n = p.size();
  std::vector<bool> leader(n, false);
  std::vector<double> d(n, std::numeric_limits<double>::infinity());
  size_t next = 0;
  for (int c = 0; c < count && c < static_cast<int>(n); ++c) {
    leader[next] = true;
    for (size_t i = 0; i < n; ++i) d[i] = std::min(d[i], (p[i] - p[next]).squaredNorm());
    next = static_cast<size_t>(std::max_element(d.begin(), d.end()) - d.begin());
  }
  return leader;
}

std::string num(double v) {
  std::string s;
  bsw::append_number(s, v);
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  // The scenario may go to standard output: every log line goes to standard error.
  spdlog::set_default_logger(spdlog::stderr_color_mt("bsw_generate"));
  spdlog::set_pattern("[%Y-%m-%d %H:%M:%S.%e] [%l] %v");
  Config c;
  CLI::App app{"Generates a lattice formation scenario of any size: a jittered cubic lattice, a k-nearest-neighbour graph checked for infinitesimal bearing rigidity, and leaders spread through the volume (enough of them that law (22)'s feed-forward loop converges at the control rate)."};
  app.add_option("--n", c.n, "Number of agents")->required()->check(CLI::Range(3, 100000));
  app.add_option("--k", c.k, "Neighbours per agent before symmetrisation (raised until rigid)")->check(CLI::Range(2, 64));
  app.add_option("--spacing", c.spacing, "Lattice spacing [m]")->check(CLI::PositiveNumber);
  app.add_option("--jitter", c.jitter, "Jitter of each lattice point, fraction of the spacing (generic bearings)")->check(CLI::Range(0.0, 0.4));
  app.add_option("--leaders", c.leaders, "Number of leaders (default: the fewest, doubling from 2, that keep the feed-forward lag under margin * k_v/k_p and every attitude synchronization mode overdamped)")->check(CLI::Range(2, 100000));
  app.add_option("--margin", c.margin, "Fraction of the feed-forward stability limit allowed for the automatic leader count")->check(CLI::Range(0.01, 1.0));
  app.add_option("--control-hz", c.control_hz, "Control and integration rate [Hz]")->check(CLI::PositiveNumber);
  app.add_option("--log-hz", c.log_hz, "Logging rate [Hz]")->check(CLI::PositiveNumber);
  app.add_option("--duration", c.duration, "Simulated time [s]")->check(CLI::Range(100.0, 1e6));
  app.add_option("--seed", c.seed, "Seed of the jitter and of the initial positions");
  app.add_option("--dynamics", c.dynamics, "Airframe model: double_integrator (Theorem 1's) or quadrotor (the paper's (6), with the loader's default limits)")
      ->check(CLI::IsMember({"double_integrator", "quadrotor"}));
  app.add_option("--path", c.path, "The formation's motion: straight (0.5 m/s along x, then a 30 degree turn) or circle (from 40 % of the run, a circle of "
                 "radius 5 lattice extents at 0.5 m/s, turning right, its heading along the tangent, with the rotating-frame terms and the attitude feed-forward)")
      ->check(CLI::IsMember({"straight", "circle"}));
  app.add_option("--name", c.name, "Scenario name (default lattice_<n>)");
  app.add_option("--out", c.out, "Output file (default: standard output)");
  BSW_CLI_PARSE(app, argc, argv);
  if (c.name.empty()) c.name = "lattice_" + std::to_string(c.n);
  const bsw::FormationGains gains;  // Table 1's k_p, k_v

  const std::vector<bsw::Vec3> p = lattice(c);
  std::vector<bsw::Edge> edges;
  std::vector<bsw::Vec3> g;
  bsw::Graph graph;
  for (;; ++c.k) {
    edges = knn_edges(p, c.k);
    graph = bsw::Graph(c.n, edges);
    g.clear();
    for (const auto& e : graph.edges()) g.push_back(bsw::bearing(p[static_cast<size_t>(e.i)], p[static_cast<size_t>(e.j)]));
    if (graph.connected() && bsw::bearing_rigidity(graph, g).rigid) break;
    spdlog::info("k = {}: not infinitesimally bearing rigid, trying k = {}", c.k, c.k + 1);
    if (c.k >= 64) {
      std::fprintf(stderr, "error: no rigid k-nearest-neighbour graph up to k = 64\n");
      return 1;
    }
  }
  std::vector<bool> leader;
  bsw::FeedforwardCheck ff;
  double mu = 0.0;
  // Attitude synchronization decays at k_q / (2 k_w) only if every mode of the grounded Laplacian
  // is overdamped, mu >= 2 k_q / k_w^2 (see README); below that the slow modes oscillate.
  // Attitude gains: Table 1's, unless the held torque would make the fastest mode ring
  // (h k_w lambda_max > 0.5, with lambda_max(L + D) <= lambda_max(L) + 1); then k_w is lowered and
  // k_q with it, keeping the slow rate k_q / (2 k_w).
  bsw::AttitudeGains att;
  const double lambda_bound = bsw::grounded_laplacian_max_eigenvalue(graph, std::vector<bool>(static_cast<size_t>(c.n), false), 1.0) + 1.0;
  if (att.kw * lambda_bound / c.control_hz > 0.5) {
    const double scale = 0.5 * c.control_hz / (att.kw * lambda_bound);
    att.kw *= scale;
    att.kq *= scale;
    spdlog::info("attitude gains lowered to k_q = {:.3g}, k_w = {:.3g} for {} Hz (lambda_max <= {:.3g})", att.kq, att.kw, c.control_hz, lambda_bound);
  }
  const double mu_wanted = 2.0 * att.kq / (att.kw * att.kw);
  // The lag and mu_min of each candidate are the loader's analysis (bsw/analysis.hpp) of the file
  // written below: the same gains (Table 1's formation gains, written out; accel_feedforward and
  // the leaders' gains left at their defaults), the same control rate and graph.
  for (int count = c.leaders > 0 ? c.leaders : 2;; count *= 2) {
    leader = spread_leaders(p, std::min(count, c.n - 1));
    const bsw::TargetSolver solver(graph, g, leader);
    // A quadrotor (with the loader's default limits) achieves its accelerations later: more leaders.
    const double airframe_lag = c.dynamics == "quadrotor" ? bsw::acceleration_lag_s(bsw::QuadrotorParams{}) : 0.0;
    ff = bsw::feedforward_check(solver.feedforward_nu_min(), gains, c.control_hz, 0, airframe_lag);
    if (!solver.unique()) ff.lag_s = INFINITY;  // no unique target: no formation to hold
    mu = bsw::attitude_sync_check(graph, leader, att, att, c.control_hz).mu_min;
    spdlog::info("{} leaders: unique {}, feed-forward lag {:.3g} s (limit {:.3g} s), attitude mu_min {:.3g} (want >= {:.3g})",
                 count, solver.unique(), ff.lag_s, ff.limit_s, mu, mu_wanted);
    if (c.leaders > 0 || (ff.lag_s <= c.margin * ff.limit_s && mu >= mu_wanted) || count >= c.n - 1) break;
  }

  // A circle five times the lattice's extent across.
  const bool circle = c.path == "circle";
  bsw::Vec3 lo = p[0], hi = p[0];
  for (const bsw::Vec3& q : p) lo = lo.cwiseMin(q), hi = hi.cwiseMax(q);
  const double radius = std::max(1.0, std::round(5.0 * (hi - lo).norm()));
  std::ostringstream y;
  const int n_leaders = static_cast<int>(std::count(leader.begin(), leader.end(), true));
  y << "# Generated by: bsw_generate";
  for (int a = 1; a < argc; ++a) y << ' ' << argv[a];
  y << "\n# A jittered " << c.n << "-agent lattice, k-nearest-neighbour graph (k = " << c.k << ", "
    << graph.edges().size() << " edges), " << n_leaders << " leaders spread through the volume.\n"
    << "# Feed-forward lag of law (22) at " << num(c.control_hz) << " Hz: " << num(ff.lag_s) << " s (limit k_v/k_p = " << num(ff.limit_s) << " s);\n"
    << "# slowest mode of attitude synchronization mu_min = " << num(mu) << " (overdamped from " << num(mu_wanted) << ").\n"
    << "format_version: 1\nname: " << c.name << "\n"
    << "description: >\n  Generated lattice of " << c.n << " agents: acquisition from +-0.3 m, scale down, a climb and "
    << (circle ? "circling (radius " + num(radius) + " m at 0.5 m/s).\n" : std::string("a 30 degree turn.\n"))
    << "seed: " << c.seed << "\nduration: " << num(c.duration) << "\n"
    << "rates: {control_hz: " << num(c.control_hz) << ", integration_hz: " << num(c.control_hz) << ", log_hz: " << num(c.log_hz) << "}\n"
    << "dynamics: " << c.dynamics << "\n"
    << "gains:\n  formation: {kp: " << num(gains.kp) << ", kv: " << num(gains.kv) << (circle ? ", rotating_frame: true" : "")
    << "}\n  attitude: {kq: " << num(att.kq) << ", kw: " << num(att.kw) << (circle ? ", accel_feedforward: 1" : "") << "}\n"
    << "defaults:\n  mass: 0.80\n  inertia: [[0.0082, 0.0, 0.0], [0.0, 0.0082, 0.0], [0.0, 0.0, 0.0149]]\n"
    << "  initial: {position_spread: 0.3}\nagents:\n";
  for (int i = 0; i < c.n; ++i) {
    const bsw::Vec3& q = p[static_cast<size_t>(i)];
    y << "  - {id: " << i + 1 << ", role: " << (leader[static_cast<size_t>(i)] ? "leader" : "follower") << ", target: ["
      << num(q.x()) << ", " << num(q.y()) << ", " << num(q.z()) << "]}\n";
  }
  y << "adjacency:\n  edges:\n";
  for (const auto& e : graph.edges()) y << "    - [" << e.i + 1 << ", " << e.j + 1 << "]\n";
  const double t1 = 0.2 * c.duration, t2 = 0.3 * c.duration, t3 = 0.4 * c.duration;
  y << "schedule:\n";
  if (circle) {
    // At rest until the turn would have begun, then onto the circle: attitude synchronization
    // has no feed-forward of the heading's acceleration, so a lattice that turns while its
    // headings still converge lags (measured at 27 agents: 2e-2 at 40 s turning from the start).
    y << "  path: {shape: circle, radius: " << num(radius) << ", speed: 0.5, turn: right, start_s: " << num(t3)
      << ", ramp_s: " << num(0.05 * c.duration) << "}\n";
  } else {
    y << "  base_velocity: [0.5, 0.0, 0.0]\n";
  }
  y << "  phases:\n"
    << "    - {name: acquisition, t_start: 0.0}\n"
    << "    - {name: scale_down, t_start: " << num(t1) << ", scale: {to: 0.8, duration: " << num(0.05 * c.duration) << "}}\n"
    << "    - {name: climb, t_start: " << num(t2) << ", altitude: {delta: -1.0, duration: " << num(0.05 * c.duration) << "}}\n";
  if (circle) {
    y << "    - {name: circling, t_start: " << num(t3) << "}\n";
  } else {
    y << "    - {name: rotation, t_start: " << num(t3) << ", heading: {delta_deg: 30.0, duration: " << num(0.12 * c.duration) << "}}\n";
  }
  y << "thresholds:\n  max_bearing_error: 1.0e-2\n  max_attitude_error: 1.0e-2\n"
    << "  final: {max_bearing_error: 1.0e-2, max_attitude_error: 1.0e-2}\n";
  const std::string text = y.str();
  try {
    (void)bsw::parse_scenario(text, c.out.empty() ? "(generated)" : c.out);
  } catch (const bsw::ScenarioError& e) {
    std::fprintf(stderr, "error: the generated scenario does not validate: %s\n", e.what());
    return 1;
  }
  if (c.out.empty()) {
    std::cout << text;
  } else {
    std::ofstream f(c.out);
    f << text;
    if (!f) {
      std::fprintf(stderr, "error: %s: cannot write\n", c.out.c_str());
      return 1;
    }
    spdlog::info("wrote {} ({} agents, {} edges, {} leaders)", c.out, c.n, graph.edges().size(), n_leaders);
  }
  return 0;
}
