#include "bsw/scenario.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <Eigen/Eigenvalues>
#include <yaml-cpp/yaml.h>

#include "bsw/rng.hpp"

namespace bsw {

namespace {

constexpr double kUnitTolerance = 1e-6;     // |g| = 1 and g_ji = -g_ij, as written in a file

/// Strict reading of YAML with errors that name the file, the field and the reason.
class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void fail(const std::string& field, const std::string& why) const {
    throw ScenarioError(file_ + ": " + field + ": " + why);
  }

  void keys(const YAML::Node& map, const std::string& path, std::initializer_list<const char*> allowed) const {
    if (!map.IsMap()) fail(path, "expected a mapping");
    for (const auto& kv : map) {
      if (!kv.first.IsScalar()) fail(path, "a key must be a name, not a list or a mapping");
      const std::string k = kv.first.Scalar();
      if (std::none_of(allowed.begin(), allowed.end(), [&](const char* a) { return k == a; })) {
        std::string list;
        for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
        fail(join(path, k), "unknown key (allowed: " + list + ")");
      }
    }
  }

  static std::string join(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
  }

  double number(const YAML::Node& n, const std::string& path) const {
    if (!n || !n.IsScalar()) fail(path, "expected a number");
    try {
      const double v = n.as<double>();
      if (!std::isfinite(v)) fail(path, "not a finite number");
      return v;
    } catch (const YAML::Exception&) {
      fail(path, "expected a number, got '" + n.Scalar() + "'");
    }
  }
  double positive(const YAML::Node& n, const std::string& path) const {
    const double v = number(n, path);
    if (!(v > 0.0)) fail(path, "must be positive");
    return v;
  }
  int integer(const YAML::Node& n, const std::string& path) const {
    const double v = number(n, path);
    if (v != std::floor(v) || std::abs(v) > 1e9) fail(path, "expected an integer");
    return static_cast<int>(v);
  }
  std::string string(const YAML::Node& n, const std::string& path) const {
    if (!n || !n.IsScalar()) fail(path, "expected a string");
    return n.Scalar();
  }
  Vec3 vec3(const YAML::Node& n, const std::string& path) const {
    if (!n || !n.IsSequence() || n.size() != 3) fail(path, "expected a list of 3 numbers");
    return {number(n[0], path + "[0]"), number(n[1], path + "[1]"), number(n[2], path + "[2]")};
  }
  Mat3 mat3(const YAML::Node& n, const std::string& path) const {
    if (!n || !n.IsSequence() || n.size() != 3) fail(path, "expected a 3x3 matrix (3 rows of 3 numbers)");
    Mat3 m;
    for (int r = 0; r < 3; ++r) m.row(r) = vec3(n[r], path + "[" + std::to_string(r) + "]").transpose();
    return m;
  }
  Quat quat(const YAML::Node& n, const std::string& path) const {
    keys(n, path, {"qw", "qx", "qy", "qz"});
    const Quat q(number(n["qw"], path + ".qw"), number(n["qx"], path + ".qx"),
                 number(n["qy"], path + ".qy"), number(n["qz"], path + ".qz"));
    if (std::abs(q.norm() - 1.0) > kUnitTolerance) fail(path, "not a unit quaternion");
    return q.normalized();
  }

 private:
  std::string file_;
};

Role parse_role(const Reader& rd, const YAML::Node& n, const std::string& path) {
  const std::string r = rd.string(n, path);
  if (r == "leader") return Role::leader;
  if (r == "follower") return Role::follower;
  rd.fail(path, "unknown role '" + r + "' (leader or follower)");
}

void parse_initial(const Reader& rd, const YAML::Node& n, const std::string& path, InitialSpec* init) {
  rd.keys(n, path, {"position", "position_spread", "velocity", "attitude", "attitude_spread_deg", "omega"});
  if (n["position"] && n["position_spread"]) rd.fail(path, "give either position or position_spread, not both");
  if (n["position"]) {
    init->random_position = false;
    init->position_W = rd.vec3(n["position"], path + ".position");
  }
  if (n["position_spread"]) {
    init->random_position = true;
    init->position_spread_m = rd.number(n["position_spread"], path + ".position_spread");
    if (init->position_spread_m < 0.0) rd.fail(path + ".position_spread", "must not be negative");
  }
  if (n["velocity"]) init->velocity_W = rd.vec3(n["velocity"], path + ".velocity");
  if (n["attitude"]) init->q_WB = rd.quat(n["attitude"], path + ".attitude");
  if (n["attitude_spread_deg"]) {
    const double d = rd.number(n["attitude_spread_deg"], path + ".attitude_spread_deg");
    if (d < 0.0 || d > 180.0) rd.fail(path + ".attitude_spread_deg", "must be within [0, 180]");
    init->attitude_spread_rad = d * kPi / 180.0;
  }
  if (n["omega"]) init->omega_B = rd.vec3(n["omega"], path + ".omega");
}

void parse_airframe(const Reader& rd, const YAML::Node& n, const std::string& path, AirframeParams* a,
                    std::vector<std::string>* warnings) {
  if (n["mass"]) {
    a->mass_kg = rd.number(n["mass"], path + ".mass");
    if (!(a->mass_kg > 0.0)) rd.fail(path + ".mass", "must be positive");
  }
  if (n["inertia"]) {
    const Mat3 j = rd.mat3(n["inertia"], path + ".inertia");
    if ((j - j.transpose()).cwiseAbs().maxCoeff() > 1e-12 * std::max(1.0, j.cwiseAbs().maxCoeff())) {
      rd.fail(path + ".inertia", "not symmetric");
    }
    Eigen::SelfAdjointEigenSolver<Mat3> es(j, Eigen::EigenvaluesOnly);
    const Vec3 ev = es.eigenvalues();
    if (!(ev(0) > 0.0)) rd.fail(path + ".inertia", "not positive definite (smallest eigenvalue " + std::to_string(ev(0)) + ")");
    if (ev(0) + ev(1) < ev(2)) {
      // No real rigid body has such moments; the paper's Table 1 inertia does. Kept: the dynamics and
      // the laws need only a symmetric positive-definite J (docs/laws.md, "Conventions", "Inertia").
      warnings->push_back(path + ".inertia: principal moments break the triangle inequality (no real rigid body has them); kept, as in the "
                          "paper's Table 1: the dynamics and the laws need only a positive-definite J, so runs are unaffected");
    }
    a->inertia = j;
  }
}

void parse_formation_gains(const Reader& rd, const YAML::Node& n, const std::string& path, FormationGains* g, bool allow_ff) {
  if (allow_ff) rd.keys(n, path, {"kp", "kv", "accel_feedforward", "rotating_frame"});
  else rd.keys(n, path, {"kp", "kv"});
  if (allow_ff && n["rotating_frame"]) {
    if (!n["rotating_frame"].IsScalar() || (n["rotating_frame"].Scalar() != "true" && n["rotating_frame"].Scalar() != "false")) {
      rd.fail(path + ".rotating_frame", "expected true or false");
    }
    g->rotating_frame = n["rotating_frame"].Scalar() == "true";
  }
  if (n["kp"]) g->kp = rd.positive(n["kp"], path + ".kp");
  if (n["kv"]) g->kv = rd.positive(n["kv"], path + ".kv");
  if (allow_ff && n["accel_feedforward"]) {
    g->accel_feedforward = rd.number(n["accel_feedforward"], path + ".accel_feedforward");
    if (g->accel_feedforward < 0.0 || g->accel_feedforward > 1.0) rd.fail(path + ".accel_feedforward", "must be within [0, 1]");
  }
}

void parse_attitude_gains(const Reader& rd, const YAML::Node& n, const std::string& path, AttitudeGains* g, bool allow_ff) {
  if (allow_ff) rd.keys(n, path, {"kq", "kw", "accel_feedforward"});
  else rd.keys(n, path, {"kq", "kw"});
  if (n["kq"]) g->kq = rd.positive(n["kq"], path + ".kq");
  if (n["kw"]) g->kw = rd.positive(n["kw"], path + ".kw");
  if (allow_ff && n["accel_feedforward"]) {
    g->accel_feedforward = rd.number(n["accel_feedforward"], path + ".accel_feedforward");
    if (g->accel_feedforward < 0.0 || g->accel_feedforward > 1.0) rd.fail(path + ".accel_feedforward", "must be within [0, 1]");
  }
}

std::optional<Maneuver> parse_maneuver(const Reader& rd, const YAML::Node& n, const std::string& path,
                                       const char* value_key, double unit) {
  if (!n) return std::nullopt;
  rd.keys(n, path, {value_key, "duration"});
  Maneuver m;
  m.value = rd.number(n[value_key], path + "." + value_key) * unit;
  m.duration = rd.positive(n["duration"], path + ".duration");
  return m;
}

// ----------------------------------------------------------------------------------------------
// The loader, one function per section of the file. Each only parses and validates what its
// section says (and what it refers to from earlier sections: agent ids, the graph); the
// structural analysis is analysis.cpp's.

void read_header(const Reader& rd, const YAML::Node& root, Scenario& s) {
  if (rd.integer(root["format_version"], "format_version") != 1) rd.fail("format_version", "unsupported (this build reads 1)");
  s.name = rd.string(root["name"], "name");
  if (root["description"]) s.description = rd.string(root["description"], "description");
  if (root["seed"]) {
    const double seed = rd.number(root["seed"], "seed");
    if (seed < 0 || seed != std::floor(seed)) rd.fail("seed", "expected a non-negative integer");
    try {
      s.seed = root["seed"].as<std::uint64_t>();
    } catch (const YAML::Exception&) {
      rd.fail("seed", "expected an integer from 0 to 18446744073709551615, written in digits");
    }
  }
  s.duration_s = rd.positive(root["duration"], "duration");
  if (root["dynamics"]) {
    const std::string d = rd.string(root["dynamics"], "dynamics");
    const std::optional<Dynamics> kind = parse_dynamics(d);
    if (!kind) rd.fail("dynamics", "unknown model '" + d + "' (this build has: double_integrator, quadrotor)");
    s.dynamics = *kind;
  }
}

void read_link(const Reader& rd, const YAML::Node& root, Scenario& s) {
  if (!root["link"]) return;
  const YAML::Node l = root["link"];
  rd.keys(l, "link", {"max_age_periods", "drop", "burst_length", "delay_periods", "edges", "reference_outages"});
  if (l["max_age_periods"]) s.link.max_age_periods = rd.integer(l["max_age_periods"], "link.max_age_periods");
  if (l["drop"]) s.link.faults.drop = rd.number(l["drop"], "link.drop");
  if (l["burst_length"]) s.link.faults.burst_length = rd.number(l["burst_length"], "link.burst_length");
  if (l["delay_periods"]) s.link.faults.delay_periods = rd.integer(l["delay_periods"], "link.delay_periods");
  if (const auto problem = link_problem(s.link)) rd.fail(problem->field, problem->reason);
  if (const YAML::Node o = l["reference_outages"]) {
    if (!o.IsSequence()) rd.fail("link.reference_outages", "expected a list of {at: SECONDS, for: SECONDS}");
    for (size_t k = 0; k < o.size(); ++k) {
      const std::string f = "link.reference_outages[" + std::to_string(k) + "]";
      rd.keys(o[k], f, {"at", "for"});
      Outage out;
      out.at_s = rd.number(o[k]["at"], f + ".at");
      out.for_s = rd.positive(o[k]["for"], f + ".for");
      if (out.at_s < 0.0) rd.fail(f + ".at", "must be at least 0");
      s.reference_outages.push_back(out);
    }
  }
}

void read_rates(const Reader& rd, const YAML::Node& root, Scenario& s) {
  if (root["rates"]) {
    const YAML::Node r = root["rates"];
    rd.keys(r, "rates", {"control_hz", "integration_hz", "log_hz"});
    if (r["control_hz"]) s.rates.control_hz = rd.positive(r["control_hz"], "rates.control_hz");
    s.rates.integration_hz = s.rates.control_hz;
    if (r["integration_hz"]) s.rates.integration_hz = rd.positive(r["integration_hz"], "rates.integration_hz");
    if (r["log_hz"]) s.rates.log_hz = rd.positive(r["log_hz"], "rates.log_hz");
  }
  const auto is_multiple = [](double a, double b) {
    const double k = a / b;
    return k >= 1.0 - 1e-12 && std::abs(k - std::round(k)) < 1e-9;
  };
  if (!is_multiple(s.rates.integration_hz, s.rates.control_hz)) rd.fail("rates.integration_hz", "must be an integer multiple of control_hz");
  if (!is_multiple(s.rates.control_hz, s.rates.log_hz)) rd.fail("rates.log_hz", "control_hz must be an integer multiple of it");
}

/// Leaders track their reference with the followers' k_p, k_v and the full acceleration
/// feed-forward, and Q_d with the attitude gains, unless the file says otherwise (a project
/// choice: the paper gives no tracking law for the leaders).
void read_gains(const Reader& rd, const YAML::Node& root, Scenario& s) {
  if (root["gains"]) {
    const YAML::Node g = root["gains"];
    rd.keys(g, "gains", {"formation", "attitude", "leader_position", "leader_attitude"});
    if (g["formation"]) parse_formation_gains(rd, g["formation"], "gains.formation", &s.formation, true);
    if (g["attitude"]) parse_attitude_gains(rd, g["attitude"], "gains.attitude", &s.sync, true);
    s.leader_position = s.formation;
    s.leader_position.accel_feedforward = 1.0;
    s.leader_position.rotating_frame = false;  // leaders track their reference, which turns itself
    s.leader_attitude = s.sync;
    s.leader_attitude.accel_feedforward = 0.0;  // a leader's tracking has its reference's
    if (g["leader_position"]) parse_formation_gains(rd, g["leader_position"], "gains.leader_position", &s.leader_position, false);
    if (g["leader_attitude"]) parse_attitude_gains(rd, g["leader_attitude"], "gains.leader_attitude", &s.leader_attitude, false);
  } else {
    s.leader_position = s.formation;
    s.leader_attitude = s.sync;
  }
}

/// The sensors (`sensor:`, after the rates): every model off unless given.
void read_sensor(const Reader& rd, const YAML::Node& root, Scenario& s) {
  if (!root["sensor"]) return;
  const YAML::Node n = root["sensor"];
  rd.keys(n, "sensor", {"bearing_sigma_deg", "field_of_view_deg", "range_sigma", "velocity_sigma", "attitude_sigma_deg",
                        "rate_hz", "latency_periods", "dropout", "gyro"});
  const auto non_negative = [&](const char* key) {
    const double v = rd.number(n[key], std::string("sensor.") + key);
    if (v < 0.0) rd.fail(std::string("sensor.") + key, "must not be negative");
    return v;
  };
  SensorParams& p = s.sensor;
  if (n["bearing_sigma_deg"]) p.bearing_sigma_rad = non_negative("bearing_sigma_deg") * kPi / 180.0;
  if (n["field_of_view_deg"]) {
    const double d = rd.number(n["field_of_view_deg"], "sensor.field_of_view_deg");
    if (!(d > 0.0 && d <= 360.0)) rd.fail("sensor.field_of_view_deg", "must be within (0, 360]");
    p.field_of_view_rad = d * kPi / 180.0;
  }
  if (n["range_sigma"]) p.range_sigma_m = non_negative("range_sigma");
  if (n["velocity_sigma"]) p.velocity_sigma_m_s = non_negative("velocity_sigma");
  if (n["attitude_sigma_deg"]) p.attitude_sigma_rad = non_negative("attitude_sigma_deg") * kPi / 180.0;
  if (n["rate_hz"]) {
    const double hz = rd.positive(n["rate_hz"], "sensor.rate_hz");
    const double k = s.rates.control_hz / hz;
    if (k < 1.0 - 1e-12 || std::abs(k - std::round(k)) > 1e-9) rd.fail("sensor.rate_hz", "control_hz must be an integer multiple of it");
    p.period_steps = static_cast<int>(std::lround(k));
  }
  if (n["latency_periods"]) {
    p.latency_periods = rd.integer(n["latency_periods"], "sensor.latency_periods");
    if (p.latency_periods < 0) rd.fail("sensor.latency_periods", "must not be negative");
  }
  if (n["dropout"]) {
    p.dropout = rd.number(n["dropout"], "sensor.dropout");
    if (!(p.dropout >= 0.0 && p.dropout < 1.0)) rd.fail("sensor.dropout", "must be in [0, 1)");
  }
  if (n["gyro"]) {
    rd.keys(n["gyro"], "sensor.gyro", {"sigma_deg_s", "bias_sigma_deg_s"});
    const auto dps = [&](const char* key) {
      const double v = rd.number(n["gyro"][key], std::string("sensor.gyro.") + key);
      if (v < 0.0) rd.fail(std::string("sensor.gyro.") + key, "must not be negative");
      return v * kPi / 180.0;
    };
    if (n["gyro"]["sigma_deg_s"]) s.gyro.sigma_rad_s = dps("sigma_deg_s");
    if (n["gyro"]["bias_sigma_deg_s"]) s.gyro.bias_sigma_rad_s = dps("bias_sigma_deg_s");
  }
}

/// The quadrotor's limits and attitude loop (`quadrotor:`, with `dynamics: quadrotor` only), for
/// every agent.
void read_quadrotor(const Reader& rd, const YAML::Node& root, const Scenario& s, QuadrotorParams* q) {
  if (!root["quadrotor"]) return;
  if (s.dynamics != Dynamics::quadrotor) rd.fail("quadrotor", "only with dynamics: quadrotor (this scenario flies " + std::string(to_string(s.dynamics)) + ")");
  const YAML::Node n = root["quadrotor"];
  rd.keys(n, "quadrotor", {"thrust", "tilt_max_deg", "body_rate_max_deg_s", "torque_max", "motor_time_constant", "attitude_loop"});
  if (n["thrust"]) {
    rd.keys(n["thrust"], "quadrotor.thrust", {"min", "max"});
    if (n["thrust"]["min"]) q->thrust_min_N = rd.number(n["thrust"]["min"], "quadrotor.thrust.min");
    if (n["thrust"]["max"]) q->thrust_max_N = rd.positive(n["thrust"]["max"], "quadrotor.thrust.max");
    if (q->thrust_min_N < 0.0) rd.fail("quadrotor.thrust.min", "must not be negative");
    if (!(q->thrust_min_N < q->thrust_max_N)) rd.fail("quadrotor.thrust", "min must be below max");
  }
  if (n["tilt_max_deg"]) {
    const double d = rd.number(n["tilt_max_deg"], "quadrotor.tilt_max_deg");
    if (!(d > 0.0 && d < 90.0)) rd.fail("quadrotor.tilt_max_deg", "must be within (0, 90)");
    q->tilt_max_rad = d * kPi / 180.0;
  }
  if (n["body_rate_max_deg_s"]) q->body_rate_max_rad_s = rd.positive(n["body_rate_max_deg_s"], "quadrotor.body_rate_max_deg_s") * kPi / 180.0;
  if (n["torque_max"]) {
    const YAML::Node t = n["torque_max"];
    q->torque_max_Nm = t.IsSequence() ? rd.vec3(t, "quadrotor.torque_max") : Vec3::Constant(rd.number(t, "quadrotor.torque_max"));
    if (!(q->torque_max_Nm.minCoeff() > 0.0)) rd.fail("quadrotor.torque_max", "must be positive");
  }
  if (n["motor_time_constant"]) {
    q->motor_time_constant_s = rd.number(n["motor_time_constant"], "quadrotor.motor_time_constant");
    if (q->motor_time_constant_s < 0.0) rd.fail("quadrotor.motor_time_constant", "must not be negative (0: no lag)");
    if (q->motor_time_constant_s > 0.0 && q->motor_time_constant_s < 2.0 / s.rates.integration_hz) {
      rd.fail("quadrotor.motor_time_constant", "below two integration steps (" + std::to_string(2.0 / s.rates.integration_hz) +
                                                   " s): raise rates.integration_hz or give 0");
    }
  }
  if (n["attitude_loop"]) {
    rd.keys(n["attitude_loop"], "quadrotor.attitude_loop", {"k_att", "k_rate"});
    if (n["attitude_loop"]["k_att"]) q->k_att = rd.positive(n["attitude_loop"]["k_att"], "quadrotor.attitude_loop.k_att");
    if (n["attitude_loop"]["k_rate"]) q->k_rate = rd.positive(n["attitude_loop"]["k_rate"], "quadrotor.attitude_loop.k_rate");
  }
  // The rate loop is explicit at the control rate: k_rate h well below 2 keeps it stable.
  if (q->k_rate / s.rates.control_hz > 0.5) {
    rd.fail("quadrotor.attitude_loop.k_rate", "k_rate / control_hz = " + std::to_string(q->k_rate / s.rates.control_hz) +
                                                  " above 0.5: the discrete rate loop would ring or diverge");
  }
}

/// The agents, with the defaults applied; the anchor is the first leader.
void read_agents(const Reader& rd, const YAML::Node& root, Scenario& s) {
  AirframeParams default_airframe;
  read_quadrotor(rd, root, s, &default_airframe.quadrotor);
  InitialSpec default_initial;
  if (root["defaults"]) {
    const YAML::Node d = root["defaults"];
    rd.keys(d, "defaults", {"mass", "inertia", "initial"});
    parse_airframe(rd, d, "defaults", &default_airframe, &s.warnings);
    if (d["initial"]) parse_initial(rd, d["initial"], "defaults.initial", &default_initial);
  }
  const YAML::Node agents = root["agents"];
  if (!agents || !agents.IsSequence() || agents.size() < 2) rd.fail("agents", "expected a list of at least 2 agents");
  std::set<int> ids;
  for (size_t k = 0; k < agents.size(); ++k) {
    const std::string path = "agents[" + std::to_string(k) + "]";
    const YAML::Node a = agents[k];
    rd.keys(a, path, {"id", "role", "mass", "inertia", "initial", "target"});
    AgentSpec spec;
    spec.id = rd.integer(a["id"], path + ".id");
    if (!ids.insert(spec.id).second) rd.fail(path + ".id", "duplicate id " + std::to_string(spec.id));
    spec.role = parse_role(rd, a["role"], path + ".role");
    spec.airframe = default_airframe;
    parse_airframe(rd, a, path, &spec.airframe, &s.warnings);
    spec.initial = default_initial;
    if (a["initial"]) parse_initial(rd, a["initial"], path + ".initial", &spec.initial);
    if (a["target"]) spec.target_F = rd.vec3(a["target"], path + ".target");
    if (spec.role == Role::leader && !spec.target_F) rd.fail(path + ".target", "a leader needs a target position (its reference starts there)");
    if (s.dynamics == Dynamics::quadrotor) {
      const QuadrotorParams& q = spec.airframe.quadrotor;
      const double hover = spec.airframe.mass_kg * kGravity;
      if (!(q.thrust_min_N < hover && hover < q.thrust_max_N)) {
        rd.fail(path + ".mass", "its hover thrust m g = " + std::to_string(hover) + " N is outside quadrotor.thrust [" +
                                    std::to_string(q.thrust_min_N) + ", " + std::to_string(q.thrust_max_N) + "] N");
      }
    }
    s.agents.push_back(spec);
  }
  s.anchor = -1;
  for (size_t i = 0; i < s.agents.size() && s.anchor < 0; ++i) {
    if (s.agents[i].role == Role::leader) s.anchor = static_cast<int>(i);
  }
  if (s.anchor < 0) rd.fail("agents", "no leader: the formation needs leaders to be unique");
}

/// An agent id in the file, as its index.
int agent_index(const Reader& rd, const Scenario& s, const YAML::Node& node, const std::string& path) {
  const int id = rd.integer(node, path);
  const int i = s.index_of(id);
  if (i < 0) rd.fail(path, "unknown agent id " + std::to_string(id));
  return i;
}

/// The links with faults of their own (`link.edges`, after the agents and the adjacency): each
/// entry names a pair of neighbours, both directions (`between: [i, j]`) or one (`from: i, to: j`),
/// and the faults that differ from the scenario's link; the others are the link's.
void read_link_edges(const Reader& rd, const YAML::Node& root, Scenario& s) {
  if (!root["link"] || !root["link"]["edges"]) return;
  const YAML::Node e = root["link"]["edges"];
  if (!e.IsSequence()) rd.fail("link.edges", "expected a list of {between: [id_i, id_j], ...} or {from: id_i, to: id_j, ...}");
  const auto neighbours = [&](int i, int j) {
    const auto& n = s.graph.neighbors(i);
    return std::any_of(n.begin(), n.end(), [&](const Graph::Neighbor& x) { return x.index == j; });
  };
  for (size_t k = 0; k < e.size(); ++k) {
    const std::string f = "link.edges[" + std::to_string(k) + "]";
    rd.keys(e[k], f, {"between", "from", "to", "drop", "burst_length", "delay_periods"});
    std::vector<std::pair<int, int>> pairs;  // (from, to), indices
    if (e[k]["between"]) {
      if (e[k]["from"] || e[k]["to"]) rd.fail(f, "give either between or from and to, not both");
      const YAML::Node b = e[k]["between"];
      if (!b.IsSequence() || b.size() != 2) rd.fail(f + ".between", "expected [id_i, id_j]");
      const int i = agent_index(rd, s, b[0], f + ".between[0]");
      const int j = agent_index(rd, s, b[1], f + ".between[1]");
      pairs = {{i, j}, {j, i}};
    } else {
      if (!e[k]["from"] || !e[k]["to"]) rd.fail(f, "give between: [id_i, id_j] (both directions) or from and to (one)");
      pairs = {{agent_index(rd, s, e[k]["from"], f + ".from"), agent_index(rd, s, e[k]["to"], f + ".to")}};
    }
    const auto [i0, j0] = pairs.front();
    const std::string id_i = std::to_string(s.agents[static_cast<size_t>(i0)].id);
    const std::string id_j = std::to_string(s.agents[static_cast<size_t>(j0)].id);
    if (i0 == j0) rd.fail(f, "agent " + id_i + " has no link to itself");
    if (!neighbours(i0, j0)) rd.fail(f, "agents " + id_i + " and " + id_j + " are not neighbours (adjacency): there is no link between them");
    if (!e[k]["drop"] && !e[k]["burst_length"] && !e[k]["delay_periods"]) rd.fail(f, "gives no fault (drop, burst_length or delay_periods)");
    LinkParams p = s.link;
    if (e[k]["drop"]) p.faults.drop = rd.number(e[k]["drop"], f + ".drop");
    if (e[k]["burst_length"]) p.faults.burst_length = rd.number(e[k]["burst_length"], f + ".burst_length");
    if (e[k]["delay_periods"]) p.faults.delay_periods = rd.integer(e[k]["delay_periods"], f + ".delay_periods");
    if (const auto problem = link_problem(p)) rd.fail(f + problem->field.substr(std::string("link").size()), problem->reason);
    for (const auto& [i, j] : pairs) {
      const int from = s.agents[static_cast<size_t>(i)].id, to = s.agents[static_cast<size_t>(j)].id;
      for (const EdgeLinkFaults& x : s.link_edges) {
        if (x.from == from && x.to == to) {
          rd.fail(f, "the link from agent " + std::to_string(from) + " to agent " + std::to_string(to) + " is given faults twice");
        }
      }
      s.link_edges.push_back({from, to, p.faults});
    }
  }
}

/// Adjacency: a symmetric non-negative matrix, an edge list, or a complete graph.
void read_adjacency(const Reader& rd, const YAML::Node& root, Scenario& s) {
  const int n = static_cast<int>(s.agents.size());
  const YAML::Node adj = root["adjacency"];
  if (!adj) rd.fail("adjacency", "missing");
  rd.keys(adj, "adjacency", {"complete", "edges", "matrix"});
  if ((adj["complete"] ? 1 : 0) + (adj["edges"] ? 1 : 0) + (adj["matrix"] ? 1 : 0) != 1) {
    rd.fail("adjacency", "give exactly one of complete, edges or matrix");
  }
  std::map<std::pair<int, int>, double> w;  // i < j
  if (adj["complete"]) {
    const double a = rd.positive(adj["complete"], "adjacency.complete");
    for (int i = 0; i < n; ++i) {
      for (int j = i + 1; j < n; ++j) w[{i, j}] = a;
    }
  } else if (adj["matrix"]) {
    const YAML::Node m = adj["matrix"];
    if (!m.IsSequence() || static_cast<int>(m.size()) != n) rd.fail("adjacency.matrix", "expected " + std::to_string(n) + " rows, one per agent in file order");
    std::vector<std::vector<double>> a(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) {
      const std::string row = "adjacency.matrix[" + std::to_string(i) + "]";
      if (!m[i].IsSequence() || static_cast<int>(m[i].size()) != n) rd.fail(row, "expected " + std::to_string(n) + " entries");
      for (int j = 0; j < n; ++j) {
        const std::string f = row + "[" + std::to_string(j) + "]";
        a[static_cast<size_t>(i)].push_back(rd.number(m[i][j], f));
        if (a[static_cast<size_t>(i)].back() < 0.0) rd.fail(f, "negative weight");
        if (i == j && a[static_cast<size_t>(i)].back() != 0.0) rd.fail(f, "self-loop (the diagonal must be 0)");
      }
    }
    for (int i = 0; i < n; ++i) {
      for (int j = i + 1; j < n; ++j) {
        const double aij = a[static_cast<size_t>(i)][static_cast<size_t>(j)];
        const double aji = a[static_cast<size_t>(j)][static_cast<size_t>(i)];
        if (aij != aji) {
          rd.fail("adjacency.matrix[" + std::to_string(i) + "][" + std::to_string(j) + "]",
                  "asymmetric: a_ij = " + std::to_string(aij) + " but a_ji = " + std::to_string(aji) + " (the graph is undirected)");
        }
        if (aij > 0.0) w[{i, j}] = aij;
      }
    }
  } else {
    const YAML::Node e = adj["edges"];
    if (!e.IsSequence()) rd.fail("adjacency.edges", "expected a list of [id_i, id_j, weight]");
    for (size_t k = 0; k < e.size(); ++k) {
      const std::string f = "adjacency.edges[" + std::to_string(k) + "]";
      if (!e[k].IsSequence() || (e[k].size() != 2 && e[k].size() != 3)) rd.fail(f, "expected [id_i, id_j] or [id_i, id_j, weight]");
      const int i = agent_index(rd, s, e[k][0], f + "[0]");
      const int j = agent_index(rd, s, e[k][1], f + "[1]");
      if (i == j) rd.fail(f, "self-loop");
      const double a = e[k].size() == 3 ? rd.number(e[k][2], f + "[2]") : 1.0;
      if (a < 0.0) rd.fail(f + "[2]", "negative weight");
      if (a == 0.0) continue;
      const auto key = std::make_pair(std::min(i, j), std::max(i, j));
      const auto it = w.find(key);
      if (it != w.end() && it->second != a) rd.fail(f, "asymmetric: this pair is listed with another weight");
      w[key] = a;
    }
  }
  std::vector<Edge> edges;
  for (const auto& [key, a] : w) edges.push_back({key.first, key.second, a});
  s.graph = Graph(n, edges);
  if (!s.graph.connected()) rd.fail("adjacency", "the graph is disconnected");
}

/// Desired bearings: given per pair, or derived from every agent's target.
void read_bearings(const Reader& rd, const YAML::Node& root, Scenario& s) {
  const size_t m = s.graph.edges().size();
  s.edge_bearings_F.assign(m, Vec3::Zero());
  const auto id = [&](int i) { return std::to_string(s.agents[static_cast<size_t>(i)].id); };
  if (!root["bearings"]) {
    for (size_t i = 0; i < s.agents.size(); ++i) {
      if (!s.agents[i].target_F) rd.fail("agents[" + std::to_string(i) + "].target", "without a bearings list, every agent needs a target");
    }
    for (size_t e = 0; e < m; ++e) {
      const Edge& ed = s.graph.edges()[e];
      const Vec3 d = *s.agents[static_cast<size_t>(ed.j)].target_F - *s.agents[static_cast<size_t>(ed.i)].target_F;
      if (d.norm() < 1e-9) rd.fail("agents[" + std::to_string(ed.j) + "].target", "coincides with the target of a neighbour");
      s.edge_bearings_F[e] = d.normalized();
    }
    return;
  }
  std::vector<bool> have(m, false);
  const auto edge_of = [&](int i, int j) -> int {
    for (const auto& nb : s.graph.neighbors(i)) {
      if (nb.index == j) return nb.edge;
    }
    return -1;
  };
  const YAML::Node b = root["bearings"];
  if (!b.IsSequence()) rd.fail("bearings", "expected a list of {from, to, g}");
  for (size_t k = 0; k < b.size(); ++k) {
    const std::string f = "bearings[" + std::to_string(k) + "]";
    rd.keys(b[k], f, {"from", "to", "g"});
    const int i = agent_index(rd, s, b[k]["from"], f + ".from");
    const int j = agent_index(rd, s, b[k]["to"], f + ".to");
    const Vec3 g = rd.vec3(b[k]["g"], f + ".g");
    if (std::abs(g.norm() - 1.0) > kUnitTolerance) rd.fail(f + ".g", "not a unit vector (norm " + std::to_string(g.norm()) + ")");
    const int e = edge_of(i, j);
    if (e < 0) rd.fail(f, "agents " + id(i) + " and " + id(j) + " are not neighbours in the adjacency");
    const Vec3 g_edge = (s.graph.edges()[static_cast<size_t>(e)].i == i ? g : Vec3(-g)).normalized();
    if (have[static_cast<size_t>(e)] && (g_edge - s.edge_bearings_F[static_cast<size_t>(e)]).norm() > kUnitTolerance) {
      rd.fail(f + ".g", "inconsistent with the bearing of the reverse pair (g*_ji must be -g*_ij)");
    }
    s.edge_bearings_F[static_cast<size_t>(e)] = g_edge;
    have[static_cast<size_t>(e)] = true;
  }
  for (size_t e = 0; e < m; ++e) {
    if (!have[e]) {
      const Edge& ed = s.graph.edges()[e];
      rd.fail("bearings", "no desired bearing for the edge " + id(ed.i) + "-" + id(ed.j));
    }
  }
}

/// The phases' default thresholds (the thresholds: section's, else 1e-3 and 1e-2) and the run's
/// final ones (thresholds.final, else those defaults).
struct PhaseDefaults {
  double max_bearing_error = 1e-3;
  double max_attitude_error = 1e-2;
};

PhaseDefaults read_thresholds(const Reader& rd, const YAML::Node& root, Scenario& s) {
  PhaseDefaults d;
  if (root["thresholds"]) {
    const YAML::Node t = root["thresholds"];
    rd.keys(t, "thresholds", {"max_bearing_error", "max_attitude_error", "final"});
    if (t["max_bearing_error"]) d.max_bearing_error = rd.positive(t["max_bearing_error"], "thresholds.max_bearing_error");
    if (t["max_attitude_error"]) d.max_attitude_error = rd.positive(t["max_attitude_error"], "thresholds.max_attitude_error");
    s.final_max_bearing_error = d.max_bearing_error;
    s.final_max_attitude_error = d.max_attitude_error;
    if (t["final"]) {
      rd.keys(t["final"], "thresholds.final", {"max_bearing_error", "max_attitude_error"});
      if (t["final"]["max_bearing_error"]) s.final_max_bearing_error = rd.positive(t["final"]["max_bearing_error"], "thresholds.final.max_bearing_error");
      if (t["final"]["max_attitude_error"]) s.final_max_attitude_error = rd.positive(t["final"]["max_attitude_error"], "thresholds.final.max_attitude_error");
    }
  } else {
    s.final_max_bearing_error = d.max_bearing_error;
    s.final_max_attitude_error = d.max_attitude_error;
  }
  return d;
}

/// schedule.path: a circle {radius, speed, turn: right|left}, a figure eight {size, period_s} or
/// waypoints {points: [[x, y], ...], speed}, each with start_s and ramp_s (default 0). The
/// waypoints' spline is built once the initial heading is known (read_schedule).
Path read_path(const Reader& rd, const YAML::Node& n) {
  const std::string f = "schedule.path";
  if (!n.IsMap()) rd.fail(f, "expected a mapping");
  const std::string shape = rd.string(n["shape"], f + ".shape");
  Path p;
  if (shape == "circle") {
    rd.keys(n, f, {"shape", "radius", "speed", "turn", "start_s", "ramp_s"});
    p.shape = Path::Shape::circle;
    p.radius_m = rd.positive(n["radius"], f + ".radius");
    p.speed_m_s = rd.positive(n["speed"], f + ".speed");
    if (n["turn"]) {
      const std::string turn = rd.string(n["turn"], f + ".turn");
      if (turn != "right" && turn != "left") rd.fail(f + ".turn", "expected right or left, got '" + turn + "'");
      p.left = turn == "left";
    }
  } else if (shape == "figure_eight") {
    rd.keys(n, f, {"shape", "size", "period_s", "start_s", "ramp_s"});
    p.shape = Path::Shape::figure_eight;
    p.size_m = rd.positive(n["size"], f + ".size");
    p.period_s = rd.positive(n["period_s"], f + ".period_s");
  } else if (shape == "waypoints") {
    rd.keys(n, f, {"shape", "points", "speed", "start_s", "ramp_s"});
    p.shape = Path::Shape::waypoints;
    p.speed_m_s = rd.positive(n["speed"], f + ".speed");
    const YAML::Node pts = n["points"];
    if (!pts || !pts.IsSequence() || pts.size() == 0) rd.fail(f + ".points", "expected a non-empty list of [x, y] points");
    for (size_t k = 0; k < pts.size(); ++k) {
      const std::string at = f + ".points[" + std::to_string(k) + "]";
      if (!pts[k].IsSequence() || pts[k].size() != 2) rd.fail(at, "expected [x, y] (world frame, metres from the start)");
      p.points.push_back({rd.number(pts[k][0], at + "[0]"), rd.number(pts[k][1], at + "[1]")});
    }
  } else {
    rd.fail(f + ".shape", "expected circle, figure_eight or waypoints, got '" + shape + "'");
  }
  for (const auto& [key, value] : {std::pair{"start_s", &p.start_s}, std::pair{"ramp_s", &p.ramp_s}}) {
    if (!n[key]) continue;
    *value = rd.number(n[key], f + "." + key);
    if (*value < 0.0) rd.fail(f + "." + key, "must not be negative");
  }
  return p;
}

/// The schedule: its motion, then its phases in order, each ending where the next starts (the
/// last at the run's duration), every manoeuvre within its phase. Thresholds are read between
/// the two, where the phases need their defaults.
void read_schedule(const Reader& rd, const YAML::Node& root, Scenario& s) {
  const YAML::Node sch = root["schedule"];
  if (!sch) rd.fail("schedule", "missing");
  rd.keys(sch, "schedule", {"base_velocity", "base_velocity_frame", "path", "initial_scale", "initial_heading_deg", "phases"});
  if (sch["path"]) {
    s.schedule.path = read_path(rd, sch["path"]);
    for (const char* k : {"base_velocity", "base_velocity_frame"}) {
      if (sch[k]) rd.fail(std::string("schedule.") + k, "not with schedule.path: the path is the formation's motion");
    }
  }
  if (sch["base_velocity_frame"]) {
    const std::string frame = rd.string(sch["base_velocity_frame"], "schedule.base_velocity_frame");
    if (frame != "world" && frame != "formation") rd.fail("schedule.base_velocity_frame", "expected world or formation, got '" + frame + "'");
    s.schedule.velocity_turns_with_heading = frame == "formation";
  }
  if (sch["base_velocity"]) s.schedule.base_velocity_W = rd.vec3(sch["base_velocity"], "schedule.base_velocity");
  if (sch["initial_scale"]) s.schedule.initial_scale = rd.positive(sch["initial_scale"], "schedule.initial_scale");
  if (sch["initial_heading_deg"]) s.schedule.initial_heading = rd.number(sch["initial_heading_deg"], "schedule.initial_heading_deg") * kPi / 180.0;
  if (Path& path = s.schedule.path; path.shape == Path::Shape::waypoints) {
    try {
      set_waypoints(&path, path.points, s.schedule.initial_heading);
    } catch (const std::invalid_argument& e) {
      rd.fail("schedule.path", e.what());
    }
  }
  s.schedule.origin_W = *s.agents[static_cast<size_t>(s.anchor)].target_F;  // a leader: it has one
  const YAML::Node phases = sch["phases"];
  if (!phases || !phases.IsSequence() || phases.size() == 0) rd.fail("schedule.phases", "expected a non-empty list");
  const PhaseDefaults def = read_thresholds(rd, root, s);
  std::set<std::string> names;
  for (size_t k = 0; k < phases.size(); ++k) {
    const std::string f = "schedule.phases[" + std::to_string(k) + "]";
    const YAML::Node p = phases[k];
    rd.keys(p, f, {"name", "t_start", "scale", "altitude", "heading", "max_bearing_error", "max_attitude_error"});
    Phase ph;
    ph.name = rd.string(p["name"], f + ".name");
    if (!names.insert(ph.name).second) rd.fail(f + ".name", "duplicate phase name '" + ph.name + "'");
    ph.t_start = rd.number(p["t_start"], f + ".t_start");
    if (k == 0 && ph.t_start != 0.0) rd.fail(f + ".t_start", "the first phase must start at 0");
    if (k > 0 && ph.t_start <= s.schedule.phases.back().t_start) rd.fail(f + ".t_start", "out of order: phases must start strictly after the previous one");
    if (ph.t_start >= s.duration_s) rd.fail(f + ".t_start", "starts at or after the end of the run (duration " + std::to_string(s.duration_s) + " s)");
    ph.scale = parse_maneuver(rd, p["scale"], f + ".scale", "to", 1.0);
    if (ph.scale && !(ph.scale->value > 0.0)) rd.fail(f + ".scale.to", "must be positive");
    ph.altitude = parse_maneuver(rd, p["altitude"], f + ".altitude", "delta", 1.0);
    ph.heading = parse_maneuver(rd, p["heading"], f + ".heading", "delta_deg", kPi / 180.0);
    if (ph.heading && s.schedule.path.shape != Path::Shape::none) {
      rd.fail(f + ".heading", "not with schedule.path: the formation's heading follows the path's tangent");
    }
    ph.max_bearing_error = p["max_bearing_error"] ? rd.positive(p["max_bearing_error"], f + ".max_bearing_error") : def.max_bearing_error;
    ph.max_attitude_error = p["max_attitude_error"] ? rd.positive(p["max_attitude_error"], f + ".max_attitude_error") : def.max_attitude_error;
    s.schedule.phases.push_back(ph);
  }
  for (size_t k = 0; k < s.schedule.phases.size(); ++k) {
    Phase& ph = s.schedule.phases[k];
    ph.t_end = k + 1 < s.schedule.phases.size() ? s.schedule.phases[k + 1].t_start : s.duration_s;
    for (const auto& [what, m] : {std::make_pair("scale", ph.scale), std::make_pair("altitude", ph.altitude), std::make_pair("heading", ph.heading)}) {
      if (m && ph.t_start + m->duration > ph.t_end + 1e-9) {
        rd.fail("schedule.phases[" + std::to_string(k) + "]." + what + ".duration",
                "the manoeuvre overlaps the next phase (ends at " + std::to_string(ph.t_start + m->duration) + " s, the phase ends at " + std::to_string(ph.t_end) + " s)");
      }
    }
  }
}

}  // namespace

Scenario load_scenario(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ScenarioError(path + ": cannot open the file");
  std::stringstream ss;
  ss << in.rdbuf();
  Scenario s = parse_scenario(ss.str(), path);
  s.source_path = path;
  return s;
}

Scenario read_scenario(const std::string& text, const std::string& file) {
  const Reader rd(file);
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    rd.fail("(document)", std::string("invalid YAML: ") + e.what());
  }
  if (!root || !root.IsMap()) rd.fail("(document)", "expected a mapping at the top level");
  rd.keys(root, "", {"format_version", "name", "description", "seed", "duration", "dynamics", "quadrotor", "sensor", "link", "rates", "gains",
                     "defaults", "agents", "adjacency", "bearings", "schedule", "thresholds"});
  Scenario s;
  s.source_text = text;
  s.source_path = file;
  read_header(rd, root, s);
  read_link(rd, root, s);
  read_rates(rd, root, s);
  read_sensor(rd, root, s);
  read_gains(rd, root, s);
  read_agents(rd, root, s);
  read_adjacency(rd, root, s);
  read_link_edges(rd, root, s);
  read_bearings(rd, root, s);
  read_schedule(rd, root, s);
  return s;
}

void set_link(Scenario& s, const LinkParams& link, const std::vector<EdgeLinkFaults>& edges, const std::string& origin) {
  if (const auto problem = link_problem(link)) throw ScenarioError(origin + ": " + problem->field + ": " + problem->reason);
  for (const EdgeLinkFaults& e : edges) {
    if (const auto problem = link_problem({link.max_age_periods, e.faults})) {
      throw ScenarioError(origin + ": " + problem->field + " of the link from agent " + std::to_string(e.from) + " to agent " +
                          std::to_string(e.to) + ": " + problem->reason);
    }
  }
  // The file again, with these links: the analysis and its warnings are those of the new links.
  Scenario changed = read_scenario(s.source_text, s.source_path);
  if (changed.link_edges.size() != edges.size()) throw ScenarioError(origin + ": link.edges: not the file's links");
  for (size_t k = 0; k < edges.size(); ++k) {
    if (changed.link_edges[k].from != edges[k].from || changed.link_edges[k].to != edges[k].to) {
      throw ScenarioError(origin + ": link.edges: not the file's links");
    }
  }
  changed.link = link;
  changed.link_edges = edges;
  Analysis a = analyse(changed);
  if (!a.ok()) throw ScenarioError(origin + ": " + a.errors.front().field + ": " + a.errors.front().reason);
  changed.checks = a.checks;
  changed.shape_W0 = std::move(a.shape_F);
  changed.warnings.insert(changed.warnings.end(), a.warnings.begin(), a.warnings.end());
  s = std::move(changed);
}

Scenario parse_scenario(const std::string& text, const std::string& file) {
  Scenario s = read_scenario(text, file);
  Analysis a = analyse(s);
  if (!a.ok()) throw ScenarioError(file + ": " + a.errors.front().field + ": " + a.errors.front().reason);
  s.checks = a.checks;
  s.shape_W0 = std::move(a.shape_F);
  s.warnings.insert(s.warnings.end(), a.warnings.begin(), a.warnings.end());
  return s;
}

}  // namespace bsw
