// Scenario files (YAML): agents, graph, desired bearings, gains, rates and the leaders' schedule.
// The format is documented in scenarios/README.md. Loading is two steps: read_scenario parses and
// validates the file section by section, then analyse (analysis.hpp) runs the structural checks;
// either throws ScenarioError("<file>: <field>: <reason>") on the first inconsistency.
#pragma once

#include <cmath>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "bsw/analysis.hpp"
#include "bsw/bearing.hpp"
#include "bsw/control.hpp"
#include "bsw/airframe.hpp"
#include "bsw/link.hpp"
#include "bsw/reference.hpp"
#include "bsw/sensor.hpp"

namespace bsw {

class ScenarioError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct InitialSpec {
  bool random_position = true;
  double position_spread_m = 0.0;    ///< uniform in +-spread per axis around the target at t = 0
  double attitude_spread_rad = 0.0;  ///< rotation about a random axis by up to this angle
  Vec3 position_W = Vec3::Zero();    ///< used when !random_position
  Vec3 velocity_W = Vec3::Zero();
  Quat q_WB = Quat::Identity();      ///< composed with the random rotation (if any)
  Vec3 omega_B = Vec3::Zero();
};

struct AgentSpec {
  int id = 0;
  Role role = Role::follower;
  AirframeParams airframe;
  InitialSpec initial;
  std::optional<Vec3> target_F;  ///< the target the file gives (formation frame = W at t = 0); leaders always have one
};

struct Rates {
  double control_hz = 1000.0;
  double integration_hz = 1000.0;
  double log_hz = 100.0;
  int substeps() const { return static_cast<int>(std::lround(integration_hz / control_hz)); }
};

struct Scenario {
  std::string name;
  std::string description;
  std::string source_path;
  std::string source_text;  ///< the file as read, copied into every run folder
  std::uint64_t seed = 1;
  double duration_s = 0.0;
  Dynamics dynamics = Dynamics::double_integrator;  ///< every agent's airframe model
  LinkParams link;                 ///< every neighbour link: the stale limit and the faults
  std::vector<EdgeLinkFaults> link_edges;  ///< links with faults of their own, each directed pair at most once
  std::vector<Outage> reference_outages;   ///< the leaders' reference lost in these windows (link.reference_outages)
  SensorParams sensor;             ///< every agent's sensor of each neighbour (exact by default)
  GyroParams gyro;                 ///< every agent's gyro (exact by default)
  Rates rates;
  FormationGains formation;        ///< followers, law (22)
  FormationGains leader_position;  ///< leaders, reference tracking
  AttitudeGains sync;              ///< law (34)
  AttitudeGains leader_attitude;   ///< leaders, tracking of Q_d
  std::vector<AgentSpec> agents;   ///< index = position in the file
  Graph graph;                     ///< over agent indices
  std::vector<Vec3> edge_bearings_F;  ///< g*_{e.i e.j} per graph edge, formation frame
  std::vector<Vec3> shape_W0;      ///< every agent's target at t = 0 (formation frame = W at t = 0), from the analysis
  int anchor = 0;                  ///< index of the first leader: the schedule's origin
  Schedule schedule;
  double final_max_bearing_error = 1e-2;
  double final_max_attitude_error = 1e-2;
  ScenarioChecks checks;           ///< the analysis' (analysis.hpp)
  std::vector<std::string> warnings;  ///< the loader's, then the analysis'

  int index_of(int id) const;
  std::vector<bool> leader_mask() const;
};

/// Replaces the scenario's links (command-line overrides): the default and the links with faults
/// of their own (the same pairs as the file's, new values), validated as the file's `link:` is
/// and with the analysis run again (the feed-forward lag grows with the delay); throws
/// ScenarioError "<origin>: <field>: <reason>" and leaves `s` unchanged when it is refused.
void set_link(Scenario& s, const LinkParams& link, const std::vector<EdgeLinkFaults>& edges, const std::string& origin);

/// The link that carries agent `sender_id`'s data to agent `receiver_id`: the scenario's link,
/// with that directed pair's own faults when `link.edges` gives them.
LinkParams link_params(const Scenario& s, int receiver_id, int sender_id);
/// The longest delay of any link [control periods].
int max_link_delay_periods(const Scenario& s);

/// Reads a scenario file and parse_scenario()s it.
Scenario load_scenario(const std::string& path);
/// Loads scenario text (`file` names it in errors): read_scenario, then analyse; refuses the
/// analysis' first error; fills in the checks, the solved shape_W0 and the analysis' warnings.
Scenario parse_scenario(const std::string& text, const std::string& file);
/// The loader alone: parses and validates every section of the text (format, rates, gains,
/// agents, adjacency, bearings, thresholds, schedule), no structural analysis: checks and
/// shape_W0 are left empty.
Scenario read_scenario(const std::string& text, const std::string& file);

/// The seeded initial states of every agent (deterministic for a given scenario).
std::vector<RigidBodyState> initial_states(const Scenario& s);

/// Per-agent controller parameters (desired bearings in neighbour order, xi_i^-1, gains).
ControllerParams controller_params(const Scenario& s, int index);

/// Leader i's target relative to the anchor in the nominal shape (its r_F for leader_reference).
Vec3 leader_offset_F(const Scenario& s, int index);

}  // namespace bsw
