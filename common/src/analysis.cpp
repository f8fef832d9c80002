#include "bsw/analysis.hpp"

#include <algorithm>
#include <cmath>

#include "bsw/scenario.hpp"

namespace bsw {

namespace {

constexpr double kXiSingular = 1e-9;        // smallest eigenvalue of xi_i below which Lemma 1 fails
constexpr double kRealizeTolerance = 1e-6;  // bearing of the solved target vs the desired one

std::string id_of(const Scenario& s, int index) { return std::to_string(s.agents[static_cast<size_t>(index)].id); }

}  // namespace

FeedforwardCheck feedforward_check(double nu_min, const FormationGains& formation, double control_hz,
                                   int delay_periods, double airframe_lag_s) {
  FeedforwardCheck c;
  c.nu_min = nu_min;
  const double h = 1.0 / control_hz;
  c.lag_s = ((1.0 + delay_periods) * h + airframe_lag_s) / (1.0 - formation.accel_feedforward * (1.0 - nu_min));
  c.limit_s = formation.kv / formation.kp;
  return c;
}

double airframe_lag_s(const Scenario& s) {
  if (s.dynamics != Dynamics::quadrotor) return 0.0;
  double lag = 0.0;
  for (const AgentSpec& a : s.agents) lag = std::max(lag, acceleration_lag_s(a.airframe.quadrotor));
  return lag;
}

AttitudeSyncCheck attitude_sync_check(const Graph& graph, const std::vector<bool>& is_leader,
                                      const AttitudeGains& sync, const AttitudeGains& leader_attitude,
                                      double control_hz) {
  AttitudeSyncCheck c;
  const double leader_weight = leader_attitude.kq / sync.kq;
  c.mu_min = grounded_laplacian_min_eigenvalue(graph, is_leader, leader_weight);
  c.slow_rate = attitude_sync_slow_rate(sync.kq, sync.kw, c.mu_min);
  c.lambda_max = grounded_laplacian_max_eigenvalue(graph, is_leader, leader_weight);
  const double h = 1.0 / control_hz;
  c.zoh = h * sync.kw * c.lambda_max;
  return c;
}

Analysis analyse(const Scenario& s) {
  Analysis a;
  const auto refuse = [&](std::string field, std::string reason) { a.errors.push_back({std::move(field), std::move(reason)}); };
  const int n = static_cast<int>(s.agents.size());
  const std::vector<bool> leaders = s.leader_mask();

  // Lemma 1: every follower's xi_i is nonsingular unless all its desired bearings are collinear.
  for (int i = 0; i < n; ++i) {
    if (!leaders[static_cast<size_t>(i)] && xi_min_eigenvalue(s.graph, s.edge_bearings_F, i) < kXiSingular) {
      refuse("agents[" + std::to_string(i) + "]", "follower " + id_of(s, i) + " has a singular xi_i: all its desired bearings are collinear (Lemma 1)");
    }
  }

  // Uniqueness of the target given the leaders (B_FF nonsingular), the target itself, and
  // whether it realises the desired bearings and the targets the file gives.
  const TargetSolver solver(s.graph, s.edge_bearings_F, leaders);
  a.checks.unique = solver.unique();
  a.checks.b_ff_min_pivot_ratio = solver.min_pivot_ratio();
  if (!solver.unique()) {
    refuse("agents", "the target formation is not unique given the leaders (B_FF is singular): add leaders or edges");
  } else {
    a.shape_F.assign(static_cast<size_t>(n), Vec3::Zero());
    for (int i = 0; i < n; ++i) {
      if (leaders[static_cast<size_t>(i)] && s.agents[static_cast<size_t>(i)].target_F) {
        a.shape_F[static_cast<size_t>(i)] = *s.agents[static_cast<size_t>(i)].target_F;
      }
    }
    solver.solve(a.shape_F);
    for (size_t e = 0; e < s.graph.edges().size(); ++e) {
      const Edge& ed = s.graph.edges()[e];
      const Vec3 d = a.shape_F[static_cast<size_t>(ed.j)] - a.shape_F[static_cast<size_t>(ed.i)];
      if (d.norm() < 1e-9 || (d.normalized() - s.edge_bearings_F[e]).norm() > kRealizeTolerance) {
        refuse("bearings", "no configuration realises them with the leaders' targets: edge " + id_of(s, ed.i) + "-" + id_of(s, ed.j) + " comes out " + (d.norm() < 1e-9 ? std::string("degenerate") : "off by " + std::to_string((d.normalized() - s.edge_bearings_F[e]).norm())));
      }
    }
    for (int i = 0; i < n; ++i) {
      const auto& t = s.agents[static_cast<size_t>(i)].target_F;
      if (t && (*t - a.shape_F[static_cast<size_t>(i)]).norm() > kRealizeTolerance * std::max(1.0, t->norm())) {
        refuse("agents[" + std::to_string(i) + "].target", "inconsistent with the bearings and the leaders' targets");
      }
    }
  }

  a.checks.rigidity = bearing_rigidity(s.graph, s.edge_bearings_F);
  if (!a.checks.rigidity.rigid) a.warnings.push_back("the framework is not infinitesimally bearing rigid (the leaders still fix a unique target)");

  // The lag of the feed-forward loop in (22) (docs/laws.md, "The loop hidden in law (22)"); its modes
  // are those of B_FF, so only a unique target has them.
  if (solver.unique()) {
    const FeedforwardCheck ff = feedforward_check(solver.feedforward_nu_min(), s.formation, s.rates.control_hz,
                                                  max_link_delay_periods(s), airframe_lag_s(s));
    a.checks.ff_nu_min = ff.nu_min;
    a.checks.ff_lag_s = ff.lag_s;
    a.checks.ff_lag_limit_s = ff.limit_s;
    if (ff.diverges()) {
      refuse("rates.control_hz", "the acceleration feed-forward of law (22) lags " + std::to_string(ff.lag_s) + " s on this graph, beyond k_v/k_p = " + std::to_string(ff.limit_s) + " s: the formation would diverge. Add leaders, raise the control rate or lower gains.formation.accel_feedforward");
    } else if (ff.lag_s >= kFeedforwardWarnFraction * ff.limit_s) {
      a.warnings.push_back("the acceleration feed-forward of law (22) lags " + std::to_string(ff.lag_s) + " s, more than " +
                           std::to_string(kFeedforwardWarnFraction) + " of k_v/k_p = " + std::to_string(ff.limit_s) +
                           " s: the formation rings and settles slowly, and diverges at the limit (a link delay adds a period each)");
    }
  }

  // Attitude synchronization with the leaders tracking Q_d: the slowest linearised mode, and the
  // fastest under the zero-order hold: omega_{k+1} = (1 - h k_w lambda) omega_k.
  const AttitudeSyncCheck sync = attitude_sync_check(s.graph, leaders, s.sync, s.leader_attitude, s.rates.control_hz);
  a.checks.sync_mu_min = sync.mu_min;
  a.checks.sync_slow_rate = sync.slow_rate;
  a.checks.sync_lambda_max = sync.lambda_max;
  a.checks.sync_zoh = sync.zoh;
  if (sync.zoh >= 2.0) {
    refuse("rates.control_hz", "attitude synchronization (34) diverges at this rate: h k_omega lambda_max = " +
           std::to_string(sync.zoh) + " >= 2 (lambda_max " + std::to_string(sync.lambda_max) +
           " of the grounded Laplacian); raise the control rate above " +
           std::to_string(0.5 * s.sync.kw * sync.lambda_max) + " Hz (twice that to avoid oscillation) or lower gains.attitude.kw");
  }
  if (sync.zoh >= 1.0) a.warnings.push_back("attitude synchronization oscillates at this control rate (h k_omega lambda_max = " + std::to_string(sync.zoh) + ")");
  return a;
}

}  // namespace bsw
