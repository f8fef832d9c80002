// The structural analysis of a scenario: what the theory asks of the graph, the desired bearings,
// the leaders, the gains and the control rate before a formation is flown. Every check and every
// formula of it lives here, once: the scenario loader (scenario.hpp) runs analyse() after parsing
// and refuses what it reports as an error, and bsw_generate calls the same functions while it
// chooses the number of leaders.
//
// From the paper (Sial et al., Drones 2022) and Zhao & Zelazo (TCNS 2017): Lemma 1 (xi_i
// nonsingular), the uniqueness of the target given the leaders (B_FF nonsingular) and
// infinitesimal bearing rigidity. This project's own analyses (docs/laws.md, "The loop hidden in law
// (22)" and "Gains: how they shape the response"): the lag of law (22)'s acceleration feed-forward
// and its limit k_v/k_p, the slowest attitude synchronization mode of (34) with the leaders
// tracking Q_d, and the zero-order-hold bound h k_w lambda_max < 2.
#pragma once

#include <string>
#include <vector>

#include "bsw/bearing.hpp"
#include "bsw/control.hpp"

namespace bsw {

struct Scenario;

/// The lag of the acceleration feed-forward loop hidden in law (22). A follower uses the last
/// received accelerations of its follower neighbours, one control period h old; per mode of
/// B_FF x = nu Xi x the loop filters the feedback with tau = h / (1 - gamma (1 - nu)), gamma the
/// accel_feedforward gain (1 in the paper: tau = h / nu). Closing the loop around delta'' = u gives
/// tau s^3 + s^2 + k_v s + k_p, stable only while tau < k_v / k_p (Routh). A link that delays
/// every sample by d control periods makes the accelerations (1 + d) h old: tau grows by 1 + d.
/// A thrust-coupled airframe achieves an acceleration only acceleration_lag_s (quadrotor.hpp)
/// after it was asked for, and it broadcasts what it achieved: the accelerations are that much
/// older again, tau = ((1 + d) h + airframe_lag) / (1 - gamma (1 - nu)). This is why a
/// quadrotor lattice needs more leaders than the double integrator's (bsw_generate --dynamics).
/// The fraction of k_v / k_p beyond which the analysis warns of the feed-forward lag (it refuses
/// at 1). Chosen here, not the paper's: on a stiff square (k_p = 20, k_v = 0.4) whose link delay
/// grows a period at a time it warns three periods before the formation is lost (tested).
inline constexpr double kFeedforwardWarnFraction = 0.5;

struct FeedforwardCheck {
  double nu_min = 1.0;   ///< TargetSolver::feedforward_nu_min
  double lag_s = 0.0;    ///< tau of the slowest mode [s]
  double limit_s = 0.0;  ///< k_v / k_p [s]
  bool diverges() const { return !(lag_s < limit_s); }
};
FeedforwardCheck feedforward_check(double nu_min, const FormationGains& formation, double control_hz,
                                   int delay_periods = 0, double airframe_lag_s = 0.0);
/// The largest acceleration_lag_s of the scenario's airframes (0 for the double integrator, which
/// applies its command at once).
double airframe_lag_s(const Scenario& s);

/// Attitude synchronization (34) with the leaders tracking Q_d, linearised: each mode mu of the
/// grounded Laplacian L + D (D_ii = k_q(leaders) / k_q for leaders) obeys
/// s^2 + k_w mu s + k_q mu / 2 = 0; with the torque held over a period h the fastest mode decays
/// as (1 - h k_w lambda_max) per step.
struct AttitudeSyncCheck {
  double mu_min = 0.0;      ///< grounded_laplacian_min_eigenvalue
  double slow_rate = 0.0;   ///< the slowest decay rate [1/s] (attitude_sync_slow_rate)
  double lambda_max = 0.0;  ///< grounded_laplacian_max_eigenvalue
  double zoh = 0.0;         ///< h k_w lambda_max: diverges from 2, rings from 1
};
AttitudeSyncCheck attitude_sync_check(const Graph& graph, const std::vector<bool>& is_leader,
                                      const AttitudeGains& sync, const AttitudeGains& leader_attitude,
                                      double control_hz);

/// Results of the structural checks, reported in summary.json.
struct ScenarioChecks {
  RigidityResult rigidity;
  bool unique = false;
  double b_ff_min_pivot_ratio = 0.0;
  double ff_nu_min = 1.0;      ///< see TargetSolver::feedforward_nu_min
  double ff_lag_s = 0.0;       ///< time constant of the lagged feed-forward loop
  double ff_lag_limit_s = 0.0; ///< k_v / k_p: the linearised loop diverges beyond it
  double sync_mu_min = 0.0;    ///< see grounded_laplacian_min_eigenvalue
  double sync_slow_rate = 0.0; ///< slowest attitude synchronization decay rate [1/s]
  double sync_lambda_max = 0.0; ///< see grounded_laplacian_max_eigenvalue
  double sync_zoh = 0.0;        ///< h k_w lambda_max: the held torque diverges from 2
};

/// A reason to refuse a scenario: the field it is about and why (ScenarioError's text is
/// "<file>: <field>: <reason>").
struct ScenarioIssue {
  std::string field;
  std::string reason;
};

struct Analysis {
  ScenarioChecks checks;
  /// Every agent's target at t = 0, formation frame (= W at t = 0): the leaders' as given, the
  /// followers' solved, p*_F = -B_FF^-1 B_FL p*_L. Empty when the target is not unique.
  std::vector<Vec3> shape_F;
  /// What makes the scenario unflyable, in the order the checks run (Lemma 1, uniqueness,
  /// realisability of the bearings and of the followers' given targets, the feed-forward lag, the
  /// held attitude torque); loading refuses the first. Empty: the scenario may be flown.
  std::vector<ScenarioIssue> errors;
  /// Kept, but worth knowing: not infinitesimally bearing rigid, attitude modes that ring.
  std::vector<std::string> warnings;
  bool ok() const { return errors.empty(); }
};

/// The analysis of a parsed scenario (read_scenario): its graph, bearings, roles, the targets
/// given in the file, its gains and its control rate. Reads nothing else and changes nothing.
Analysis analyse(const Scenario& s);

}  // namespace bsw
