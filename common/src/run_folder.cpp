#include "bsw/run_folder.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace bsw {

namespace fs = std::filesystem;

void append_number(std::string& out, double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

namespace {

void append_int(std::string& out, long long v) {
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

std::FILE* open_or_throw(const fs::path& p) {
  std::FILE* f = std::fopen(p.c_str(), "wb");
  if (f == nullptr) throw std::runtime_error(p.string() + ": cannot open for writing");
  return f;
}

void write_all(std::FILE* f, std::string& buf, const std::string& what) {
  if (!buf.empty() && std::fwrite(buf.data(), 1, buf.size(), f) != buf.size()) {
    throw std::runtime_error(what + ": write failed (disk full?)");
  }
  buf.clear();
}

/// write_all, then out of the stdio buffer too: the file holds everything so far.
void write_out(std::FILE* f, std::string& buf, const std::string& what) {
  write_all(f, buf, what);
  if (std::fflush(f) != 0 || std::ferror(f)) throw std::runtime_error(what + ": write failed");
}

std::string json_string(const std::string& s) {
  std::string o = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      o += '\\';
      o += c;
    } else if (c == '\n') {
      o += "\\n";
    } else if (static_cast<unsigned char>(c) < 0x20) {
      o += ' ';
    } else {
      o += c;
    }
  }
  return o + "\"";
}

std::string json_number(double v) {
  if (!std::isfinite(v)) return "null";
  std::string o;
  append_number(o, v);
  return o;
}

void append_phase(std::string& j, const PhaseResult& p, bool with_name, const char* indent) {
  j += "{";
  if (with_name) j += "\"name\": " + json_string(p.name) + ", ";
  j += std::string("\"t_start\": ") + json_number(p.t_start) + ", \"t_end\": " + json_number(p.t_end) + ",\n";
  j += indent;
  j += " \"max_bearing_error_end\": " + (p.measured ? json_number(p.max_bearing_error_end) : "null") +
       ", \"max_attitude_error_end\": " + (p.measured ? json_number(p.max_attitude_error_end) : "null") + ",\n";
  j += indent;
  j += " \"edges_unjudged\": " + std::to_string(p.edges_unjudged) + ",";
  j += " \"threshold_bearing_error\": " + json_number(p.threshold_bearing) +
       ", \"threshold_attitude_error\": " + json_number(p.threshold_attitude) +
       ", \"pass\": " + (p.measured ? (p.pass() ? "true" : "false") : "null") + "}";
}

std::string json_vec3(const Vec3& v) {
  return "[" + json_number(v.x()) + ", " + json_number(v.y()) + ", " + json_number(v.z()) + "]";
}

std::string json_formation_gains(const FormationGains& g) {
  return "{\"kp\": " + json_number(g.kp) + ", \"kv\": " + json_number(g.kv) +
         ", \"accel_feedforward\": " + json_number(g.accel_feedforward) +
         ", \"rotating_frame\": " + (g.rotating_frame ? "true" : "false") + "}";
}

std::string json_attitude_gains(const AttitudeGains& g) {
  return "{\"kq\": " + json_number(g.kq) + ", \"kw\": " + json_number(g.kw) +
         ", \"accel_feedforward\": " + json_number(g.accel_feedforward) + "}";
}

std::string json_maneuver(const char* kind, double t_start, const Maneuver& m, const char* value_key) {
  return std::string("{\"kind\": \"") + kind + "\", \"t_start\": " + json_number(t_start) +
         ", \"duration\": " + json_number(m.duration) + ", \"" + value_key + "\": " + json_number(m.value) + "}";
}

/// schedule.path: null, or its shape and numbers (SI units; the circle's turn as "left"/"right").
std::string json_path(const Path& p) {
  switch (p.shape) {
    case Path::Shape::none: return "null";
    case Path::Shape::circle:
      return "{\"shape\": " + json_string(to_string(p.shape)) + ", \"radius\": " + json_number(p.radius_m) + ", \"speed\": " + json_number(p.speed_m_s) +
             ", \"turn\": " + (p.left ? "\"left\"" : "\"right\"") + ", \"start_s\": " + json_number(p.start_s) +
             ", \"ramp_s\": " + json_number(p.ramp_s) + "}";
    case Path::Shape::figure_eight:
      return "{\"shape\": " + json_string(to_string(p.shape)) + ", \"size\": " + json_number(p.size_m) + ", \"period_s\": " + json_number(p.period_s) +
             ", \"start_s\": " + json_number(p.start_s) + ", \"ramp_s\": " + json_number(p.ramp_s) + "}";
    case Path::Shape::waypoints: {
      std::string pts;
      for (const auto& q : p.points) pts += std::string(pts.empty() ? "" : ", ") + "[" + json_number(q[0]) + ", " + json_number(q[1]) + "]";
      return "{\"shape\": " + json_string(to_string(p.shape)) + ", \"points\": [" + pts + "], \"speed\": " + json_number(p.speed_m_s) +
             ", \"start_s\": " + json_number(p.start_s) + ", \"ramp_s\": " + json_number(p.ramp_s) + ", \"length\": " + json_number(p.end()) + "}";
    }
  }
  return "null";
}

/// The scenario as loaded: every number the run used, defaults applied, as the Scenario holds
/// them (angles in radians), so that no reader of a run folder needs to parse scenario.yaml.
std::string json_resolved_scenario(const Scenario& s) {
  std::string j = "{\n";
  j += "    \"name\": " + json_string(s.name) + ", \"description\": " + json_string(s.description) + ",\n";
  j += "    \"seed\": " + std::to_string(s.seed) + ", \"duration\": " + json_number(s.duration_s) +
       ", \"dynamics\": " + json_string(to_string(s.dynamics)) + ",\n";
  {
    const SensorParams& n = s.sensor;
    j += "    \"sensor\": {\"bearing_sigma_rad\": " + json_number(n.bearing_sigma_rad) + ", \"field_of_view_rad\": " +
         json_number(n.field_of_view_rad) + ", \"range_sigma\": " + json_number(n.range_sigma_m) + ", \"velocity_sigma\": " +
         json_number(n.velocity_sigma_m_s) + ", \"attitude_sigma_rad\": " + json_number(n.attitude_sigma_rad) +
         ",\n               \"period_steps\": " + std::to_string(n.period_steps) + ", \"latency_periods\": " +
         std::to_string(n.latency_periods) + ", \"dropout\": " + json_number(n.dropout) + ", \"gyro_sigma_rad_s\": " +
         json_number(s.gyro.sigma_rad_s) + ", \"gyro_bias_sigma_rad_s\": " + json_number(s.gyro.bias_sigma_rad_s) + "},\n";
  }
  if (s.dynamics == Dynamics::quadrotor && !s.agents.empty()) {
    // The file's quadrotor: block, the same for every agent.
    const QuadrotorParams& q = s.agents.front().airframe.quadrotor;
    j += "    \"quadrotor\": {\"thrust_min\": " + json_number(q.thrust_min_N) + ", \"thrust_max\": " + json_number(q.thrust_max_N) +
         ", \"tilt_max_rad\": " + json_number(q.tilt_max_rad) + ", \"body_rate_max_rad_s\": " + json_number(q.body_rate_max_rad_s) +
         ",\n                  \"torque_max\": " + json_vec3(q.torque_max_Nm) + ", \"motor_time_constant\": " +
         json_number(q.motor_time_constant_s) + ", \"k_att\": " + json_number(q.k_att) + ", \"k_rate\": " + json_number(q.k_rate) + "},\n";
  } else {
    j += "    \"quadrotor\": null,\n";
  }
  j += "    \"rates\": {\"control_hz\": " + json_number(s.rates.control_hz) + ", \"integration_hz\": " +
       json_number(s.rates.integration_hz) + ", \"log_hz\": " + json_number(s.rates.log_hz) + "},\n";
  j += "    \"link\": {\"max_age_periods\": " + std::to_string(s.link.max_age_periods) + ", \"drop\": " +
       json_number(s.link.faults.drop) + ", \"burst_length\": " + json_number(s.link.faults.burst_length) +
       ", \"delay_periods\": " + std::to_string(s.link.faults.delay_periods) + ",\n             \"edges\": [";
  for (size_t k = 0; k < s.link_edges.size(); ++k) {
    const EdgeLinkFaults& e = s.link_edges[k];
    j += std::string(k ? ", " : "") + "{\"from\": " + std::to_string(e.from) + ", \"to\": " + std::to_string(e.to) +
         ", \"drop\": " + json_number(e.faults.drop) + ", \"burst_length\": " + json_number(e.faults.burst_length) +
         ", \"delay_periods\": " + std::to_string(e.faults.delay_periods) + "}";
  }
  j += "]},\n";
  j += "    \"gains\": {\"formation\": " + json_formation_gains(s.formation) + ", \"attitude\": " +
       json_attitude_gains(s.sync) + ",\n";
  j += "              \"leader_position\": " + json_formation_gains(s.leader_position) + ", \"leader_attitude\": " +
       json_attitude_gains(s.leader_attitude) + "},\n";
  j += "    \"thresholds\": {\"final\": {\"max_bearing_error\": " + json_number(s.final_max_bearing_error) +
       ", \"max_attitude_error\": " + json_number(s.final_max_attitude_error) + "}},\n";
  const Schedule& sch = s.schedule;
  j += "    \"schedule\": {\"base_velocity\": " + json_vec3(sch.base_velocity_W) + ", \"base_velocity_frame\": " +
       (sch.velocity_turns_with_heading ? "\"formation\"" : "\"world\"") + ", \"origin\": " + json_vec3(sch.origin_W) +
       ", \"initial_scale\": " + json_number(sch.initial_scale) + ", \"initial_heading_rad\": " +
       json_number(sch.initial_heading) + ",\n      \"path\": " + json_path(sch.path) + ",\n      \"phases\": [";
  for (size_t k = 0; k < sch.phases.size(); ++k) {
    const Phase& ph = sch.phases[k];
    j += (k == 0 ? "\n        " : ",\n        ");
    j += "{\"name\": " + json_string(ph.name) + ", \"t_start\": " + json_number(ph.t_start) + ", \"t_end\": " +
         json_number(ph.t_end) + ", \"max_bearing_error\": " + json_number(ph.max_bearing_error) +
         ", \"max_attitude_error\": " + json_number(ph.max_attitude_error) + ", \"manoeuvres\": [";
    std::vector<std::string> m;
    if (ph.scale) m.push_back(json_maneuver("scale", ph.t_start, *ph.scale, "to"));
    if (ph.altitude) m.push_back(json_maneuver("altitude", ph.t_start, *ph.altitude, "delta_z"));
    if (ph.heading) m.push_back(json_maneuver("heading", ph.t_start, *ph.heading, "delta_rad"));
    for (size_t i = 0; i < m.size(); ++i) j += (i == 0 ? "" : ", ") + m[i];
    j += "]}";
  }
  j += "]},\n    \"agents\": [";
  for (size_t i = 0; i < s.agents.size(); ++i) {
    const AgentSpec& a = s.agents[i];
    const Mat3& J = a.airframe.inertia;
    const InitialSpec& x0 = a.initial;
    j += (i == 0 ? "\n      " : ",\n      ");
    j += "{\"id\": " + std::to_string(a.id) + ", \"role\": " + (a.role == Role::leader ? "\"leader\"" : "\"follower\"") +
         ", \"mass\": " + json_number(a.airframe.mass_kg) + ", \"inertia\": [" + json_vec3(J.row(0).transpose()) + ", " +
         json_vec3(J.row(1).transpose()) + ", " + json_vec3(J.row(2).transpose()) + "],\n       \"target\": " +
         (i < s.shape_W0.size() ? json_vec3(s.shape_W0[i]) : "null") + ", \"target_given\": " +
         (a.target_F ? json_vec3(*a.target_F) : "null") + ",\n       \"initial\": {\"random_position\": " +
         (x0.random_position ? "true" : "false") + ", \"position_spread\": " + json_number(x0.position_spread_m) +
         ", \"position\": " + json_vec3(x0.position_W) + ", \"velocity\": " + json_vec3(x0.velocity_W) +
         ", \"attitude\": {\"qw\": " + json_number(x0.q_WB.w()) + ", \"qx\": " + json_number(x0.q_WB.x()) +
         ", \"qy\": " + json_number(x0.q_WB.y()) + ", \"qz\": " + json_number(x0.q_WB.z()) +
         "}, \"attitude_spread_rad\": " + json_number(x0.attitude_spread_rad) + ", \"omega\": " + json_vec3(x0.omega_B) + "}}";
  }
  j += s.agents.empty() ? "]\n  }" : "\n    ]\n  }";
  return j;
}

}  // namespace

const char* to_string(Outcome o) {
  switch (o) {
    case Outcome::completed: return "completed";
    case Outcome::landed: return "landed";
    case Outcome::lost: return "lost";
    case Outcome::interrupted: return "interrupted";
  }
  return "?";
}

int RunSummary::phases_reached() const {
  return static_cast<int>(std::count_if(phases.begin(), phases.end(), [](const PhaseResult& p) { return p.measured; }));
}

bool RunSummary::pass() const {
  if (outcome != Outcome::completed) return false;
  for (const auto& p : phases) {
    if (p.measured && !p.pass()) return false;
  }
  return final.pass();
}

std::string summary_table(const RunSummary& r) {
  std::string out;
  char line[256];
  std::snprintf(line, sizeof line, "%-14s %8s %8s %14s %14s  %s\n", "phase", "t_start", "t_end", "max bearing", "max attitude", "result");
  out += line;
  const auto row = [&](const PhaseResult& p) {
    if (!p.measured) {
      std::snprintf(line, sizeof line, "%-14s %8.2f %8.2f %14s %14s  not reached\n", p.name.c_str(), p.t_start, p.t_end, "-", "-");
    } else {
      char unjudged[48] = "";
      if (p.edges_unjudged > 0) std::snprintf(unjudged, sizeof unjudged, " (%d edges not judged)", p.edges_unjudged);
      std::snprintf(line, sizeof line, "%-14s %8.2f %8.2f %9.3e<%-4.0e %9.3e<%-4.0e  %s%s\n", p.name.c_str(), p.t_start, p.t_end,
                    p.max_bearing_error_end, p.threshold_bearing, p.max_attitude_error_end, p.threshold_attitude,
                    p.pass() ? "PASS" : "FAIL", unjudged);
    }
    out += line;
  };
  for (const auto& p : r.phases) row(p);
  row(r.final);
  for (const AgentLoss& l : r.losses) {
    std::snprintf(line, sizeof line, "agent %d missing from t = %.3f s (step %lld, %s)", l.agent_id, l.t,
                  static_cast<long long>(l.k), l.reason.c_str());
    out += line;
    if (l.k_back >= 0) {
      std::snprintf(line, sizeof line, ", back at step %lld", static_cast<long long>(l.k_back));
      out += line;
    }
    if (!l.edges.empty()) {
      out += "; its edges";
      for (const auto& [i, j] : l.edges) out += " " + std::to_string(i) + "-" + std::to_string(j);
      out += l.k_back >= 0 ? " were not judged meanwhile" : " are not judged";
    }
    out += "\n";
  }
  const char* word = r.outcome == Outcome::completed ? (r.pass() ? "PASS" : "FAIL")
                     : r.outcome == Outcome::landed  ? "LANDED"
                     : r.outcome == Outcome::lost    ? "LOST"
                                                     : "INTERRUPTED";
  std::snprintf(line, sizeof line, "%s: %s, %lld control steps in %.3f s of wall time\n", word, to_string(r.outcome),
                static_cast<long long>(r.control_steps), r.wall_time_s);
  out += line;
  // What was judged: a phase not reached is neither passed nor failed, and a short run says so.
  const int reached = r.phases_reached();
  const int total = static_cast<int>(r.phases.size());
  if (reached < total) {
    std::snprintf(line, sizeof line, "judged %d of %d phases and the end: %d not reached (the run ended at %.2f s)\n", reached, total,
                  total - reached, r.t_end);
    out += line;
  }
  return out;
}

RunSummary make_summary(const Scenario& s, const std::string& source, double duration_s, double log_hz) {
  RunSummary r;
  r.source = source;
  r.duration_s = duration_s;
  r.log_hz = log_hz;
  const double hz = s.rates.control_hz;
  for (const Phase& ph : s.schedule.phases) {
    PhaseResult p;
    p.name = ph.name;
    p.t_start = ph.t_start;
    p.t_end = ph.t_end;
    p.k_end = std::llround(ph.t_end * hz);
    p.threshold_bearing = ph.max_bearing_error;
    p.threshold_attitude = ph.max_attitude_error;
    r.phases.push_back(p);
  }
  r.final.name = "final";
  r.final.t_start = 0.0;
  r.final.t_end = duration_s;
  r.final.k_end = std::llround(duration_s * hz);
  r.final.threshold_bearing = s.final_max_bearing_error;
  r.final.threshold_attitude = s.final_max_attitude_error;
  return r;
}

RunFolderWriter::RunFolderWriter(const std::string& dir, const Scenario& s)
    : s_(s), targets_(s.graph, s.edge_bearings_F, s.leader_mask()), dir_(dir) {
  fs::create_directories(dir_);
  {
    std::ofstream copy(fs::path(dir_) / "scenario.yaml", std::ios::binary);
    copy << s.source_text;
    if (!copy) throw std::runtime_error(dir_ + "/scenario.yaml: cannot write");
  }
  agents_ = open_or_throw(fs::path(dir_) / "agents.csv");
  edges_ = open_or_throw(fs::path(dir_) / "edges.csv");
  abuf_ = "t,agent,role,px,py,pz,vx,vy,vz,qw,qx,qy,qz,wx,wy,wz,position_error\n";
  ebuf_ = "t,i,j,bearing_error,attitude_error\n";
  batch_size_ = std::max<size_t>(1, 2048 / std::max<size_t>(1, s.agents.size() + s.graph.edges().size()));
  thread_ = std::thread(&RunFolderWriter::worker, this);
}

RunFolderWriter::~RunFolderWriter() {
  try {
    stop_worker();
  } catch (...) {  // an I/O error already reported by finish(), or a run abandoned by an exception
  }
  if (agents_) std::fclose(agents_);
  if (edges_) std::fclose(edges_);
  if (actuators_) std::fclose(actuators_);
}

void RunFolderWriter::log_actuators(double t, const std::vector<const ActuatorSample*>& a) {
  if (s_.dynamics != Dynamics::quadrotor) return;
  if (actuators_ == nullptr) {  // opened by the first sample: a run that logs none has no actuators.csv
    actuators_ = open_or_throw(fs::path(dir_) / "actuators.csv");
    cbuf_ = "t,agent,ux,uy,uz,ux_limited,uy_limited,uz_limited,thrust_demand,thrust,tau_demand_x,tau_demand_y,tau_demand_z,"
            "tau_x,tau_y,tau_z,tilt,saturated\n";
  }
  for (size_t i = 0; i < a.size() && i < s_.agents.size(); ++i) {
    if (a[i] == nullptr) continue;
    const ActuatorSample& c = *a[i];
    // saturated: 1 the acceleration was cut (tilt limit or thrust range), 2 the thrust clipped,
    // 4 a torque component clipped.
    int saturated = 0;
    if ((c.accel_demand_F - c.accel_limited_F).norm() > 1e-12 * std::max(1.0, c.accel_demand_F.norm())) saturated |= 1;
    if (c.demand.thrust_N != c.applied.thrust_N) saturated |= 2;
    if (c.demand.torque_B != c.applied.torque_B) saturated |= 4;
    append_number(cbuf_, t);
    cbuf_ += ',';
    append_int(cbuf_, s_.agents[i].id);
    for (const double v : {c.accel_demand_F.x(), c.accel_demand_F.y(), c.accel_demand_F.z(), c.accel_limited_F.x(),
                           c.accel_limited_F.y(), c.accel_limited_F.z(), c.demand.thrust_N, c.applied.thrust_N,
                           c.demand.torque_B.x(), c.demand.torque_B.y(), c.demand.torque_B.z(), c.applied.torque_B.x(),
                           c.applied.torque_B.y(), c.applied.torque_B.z(), c.tilt_rad}) {
      cbuf_ += ',';
      append_number(cbuf_, v);
    }
    cbuf_ += ',';
    append_int(cbuf_, saturated);
    cbuf_ += '\n';
  }
  if (cbuf_.size() > (1u << 20)) write_all(actuators_, cbuf_, dir_ + "/actuators.csv");
}

void RunFolderWriter::stop_worker() {
  if (!thread_.joinable()) return;
  hand_over();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    closing_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void RunFolderWriter::log(double t, const std::vector<RigidBodyState>& x, const Quat& q_WD,
                          const std::vector<EdgeError>& errors, const std::vector<bool>* present) {
  pending_.emplace_back();
  Sample& sample = pending_.back();
  sample.t = t;
  sample.q_WD = q_WD;
  sample.x = x;
  sample.errors = errors;
  if (present) {
    sample.present = *present;
  } else {
    sample.present.assign(x.size(), true);
  }
  if (pending_.size() >= batch_size_) hand_over();
}

void RunFolderWriter::hand_over() {
  if (pending_.empty()) return;
  constexpr size_t kMaxQueued = 8;  // bounds memory: the simulation waits for a slow disk
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait(lock, [&] { return queue_.size() < kMaxQueued || error_; });
  if (error_) std::rethrow_exception(error_);
  queue_.push_back(std::move(pending_));
  if (!spare_.empty()) {
    pending_ = std::move(spare_.back());
    spare_.pop_back();
  }
  pending_.clear();
  lock.unlock();
  cv_.notify_all();
}

void RunFolderWriter::flush() {
  hand_over();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (error_) std::rethrow_exception(error_);
    flush_requested_ = true;
  }
  cv_.notify_all();
  if (actuators_) write_out(actuators_, cbuf_, dir_ + "/actuators.csv");  // the caller's own
}

void RunFolderWriter::worker() {
  for (;;) {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [&] { return !queue_.empty() || closing_ || flush_requested_; });
    if (queue_.empty() && !flush_requested_) return;  // closing, and nothing is left
    // The queued batches first; a flush once they are formatted.
    const bool flush = queue_.empty();
    Batch batch;
    if (flush) {
      flush_requested_ = false;
    } else {
      batch = std::move(queue_.front());
      queue_.pop_front();
    }
    lock.unlock();
    cv_.notify_all();
    try {
      for (const Sample& sample : batch) format(sample);
      if (flush) {
        write_out(agents_, abuf_, dir_ + "/agents.csv");
        write_out(edges_, ebuf_, dir_ + "/edges.csv");
      }
    } catch (...) {
      lock.lock();
      error_ = std::current_exception();
      queue_.clear();
      cv_.notify_all();
      return;
    }
    if (flush) continue;
    lock.lock();
    spare_.push_back(std::move(batch));  // recycled by hand_over()
  }
}

void RunFolderWriter::format(const Sample& sample) {
  const double t = sample.t;
  const auto& x = sample.x;
  const auto& errors = sample.errors;
  // delta_i = p_i - p*_i: the followers' unique targets given where the leaders are, solved in
  // the desired formation frame (where the bearings g*_F are expressed) and rotated back. It is
  // undefined (an empty field) for the leaders themselves, and while a leader is missing.
  bool leaders_present = true;
  target_buf_.resize(x.size());
  const Quat q_DW = sample.q_WD.conjugate();
  for (size_t i = 0; i < x.size(); ++i) {
    target_buf_[i] = q_DW * x[i].p_W;
    if (s_.agents[i].role == Role::leader) leaders_present = leaders_present && sample.present[i];
  }
  if (leaders_present) targets_.solve(target_buf_);
  for (size_t i = 0; i < x.size(); ++i) {
    if (!sample.present[i]) continue;
    const RigidBodyState& a = x[i];
    append_number(abuf_, t);
    abuf_ += ',';
    append_int(abuf_, s_.agents[i].id);
    abuf_ += s_.agents[i].role == Role::leader ? ",leader" : ",follower";
    for (const double v : {a.p_W.x(), a.p_W.y(), a.p_W.z(), a.v_W.x(), a.v_W.y(), a.v_W.z(), a.q_WB.w(),
                           a.q_WB.x(), a.q_WB.y(), a.q_WB.z(), a.omega_B.x(), a.omega_B.y(), a.omega_B.z()}) {
      abuf_ += ',';
      append_number(abuf_, v);
    }
    abuf_ += ',';
    if (leaders_present && s_.agents[i].role == Role::follower) {
      append_number(abuf_, (q_DW * a.p_W - target_buf_[i]).norm());
    }
    abuf_ += '\n';
  }
  const auto& edges = s_.graph.edges();
  for (size_t e = 0; e < edges.size(); ++e) {
    if (!sample.present[static_cast<size_t>(edges[e].i)] || !sample.present[static_cast<size_t>(edges[e].j)]) continue;
    append_number(ebuf_, t);
    ebuf_ += ',';
    append_int(ebuf_, s_.agents[static_cast<size_t>(edges[e].i)].id);
    ebuf_ += ',';
    append_int(ebuf_, s_.agents[static_cast<size_t>(edges[e].j)].id);
    ebuf_ += ',';
    append_number(ebuf_, errors[e].bearing);
    ebuf_ += ',';
    append_number(ebuf_, errors[e].attitude);
    ebuf_ += '\n';
  }
  flush_if_large();
}

void RunFolderWriter::flush_if_large() {
  constexpr size_t kChunk = 1 << 20;
  if (abuf_.size() > kChunk) write_all(agents_, abuf_, dir_ + "/agents.csv");
  if (ebuf_.size() > kChunk) write_all(edges_, ebuf_, dir_ + "/edges.csv");
}

void RunFolderWriter::finish(const RunSummary& r) {
  stop_worker();
  if (error_) std::rethrow_exception(error_);
  write_out(agents_, abuf_, dir_ + "/agents.csv");
  write_out(edges_, ebuf_, dir_ + "/edges.csv");
  if (actuators_) write_out(actuators_, cbuf_, dir_ + "/actuators.csv");
  const ScenarioChecks& c = s_.checks;
  std::string j = "{\n";
  j += "  \"format_version\": " + std::to_string(kRunFolderFormatVersion) + ",\n";
  j += "  \"scenario\": " + json_string(s_.name) + ",\n";
  j += "  \"resolved_scenario\": " + json_resolved_scenario(s_) + ",\n";
  j += "  \"source\": " + json_string(r.source) + ",\n";
  j += "  \"agents\": " + std::to_string(s_.agents.size()) + ", \"edges\": " + std::to_string(s_.graph.edges().size()) + ",\n";
  j += "  \"duration\": " + json_number(r.duration_s) + ", \"t_end\": " + json_number(r.t_end) + ",\n";
  j += "  \"rates\": {\"control_hz\": " + json_number(s_.rates.control_hz) + ", \"integration_hz\": " +
       json_number(s_.rates.integration_hz) + ", \"log_hz\": " + json_number(r.log_hz) + "},\n";
  j += "  \"phases\": [\n";
  for (size_t k = 0; k < r.phases.size(); ++k) {
    j += "    ";
    append_phase(j, r.phases[k], true, "    ");
    j += k + 1 < r.phases.size() ? ",\n" : "\n";
  }
  j += "  ],\n  \"final\": ";
  append_phase(j, r.final, false, "  ");
  j += ",\n  \"checks\": {\n";
  j += "    \"rigidity\": {\"infinitesimally_rigid\": " + std::string(c.rigidity.rigid ? "true" : "false") +
       ", \"rank\": " + std::to_string(c.rigidity.rank) + ", \"expected_rank\": " +
       std::to_string(c.rigidity.expected_rank) + ", \"method\": " + json_string(c.rigidity.method) + "},\n";
  j += "    \"uniqueness\": {\"unique\": " + std::string(c.unique ? "true" : "false") +
       ", \"b_ff_min_pivot_ratio\": " + json_number(c.b_ff_min_pivot_ratio) + "},\n";
  j += "    \"feedforward\": {\"nu_min\": " + json_number(c.ff_nu_min) + ", \"lag_s\": " + json_number(c.ff_lag_s) +
       ", \"limit_s\": " + json_number(c.ff_lag_limit_s) + "},\n";
  j += "    \"attitude_sync\": {\"mu_min\": " + json_number(c.sync_mu_min) + ", \"slow_rate\": " + json_number(c.sync_slow_rate) +
       ", \"lambda_max\": " + json_number(c.sync_lambda_max) + ", \"zoh\": " + json_number(c.sync_zoh) + "}\n  },\n";
  // The graph as flown: who leads, every undirected edge (the pairs of edges.csv) with its weight and g*_ij
  // in the formation frame, so that tools need not re-derive them from the scenario file.
  j += "  \"graph\": {\"leaders\": [";
  bool first = true;
  for (const AgentSpec& a : s_.agents) {
    if (a.role != Role::leader) continue;
    j += (first ? "" : ", ") + std::to_string(a.id);
    first = false;
  }
  j += "],\n    \"edges\": [";
  const auto& edges = s_.graph.edges();
  for (size_t e = 0; e < edges.size(); ++e) {
    const Vec3& g = s_.edge_bearings_F[e];
    j += (e == 0 ? "\n      " : ",\n      ");
    j += "{\"i\": " + std::to_string(s_.agents[static_cast<size_t>(edges[e].i)].id) +
         ", \"j\": " + std::to_string(s_.agents[static_cast<size_t>(edges[e].j)].id) +
         ", \"weight\": " + json_number(edges[e].weight) + ", \"g_F\": [" + json_number(g.x()) + ", " +
         json_number(g.y()) + ", " + json_number(g.z()) + "]}";
  }
  j += "]},\n";
  j += "  \"run\": {\"control_steps\": " + std::to_string(r.control_steps) + ", \"wall_time_s\": " + json_number(r.wall_time_s) +
       ", \"interrupted\": " + (r.outcome == Outcome::interrupted ? "true" : "false") + "},\n";
  j += "  \"outcome\": " + json_string(to_string(r.outcome)) + ",\n";
  j += "  \"losses\": [";
  for (size_t k = 0; k < r.losses.size(); ++k) {
    const AgentLoss& l = r.losses[k];
    j += (k == 0 ? "\n    " : ",\n    ");
    j += "{\"agent\": " + std::to_string(l.agent_id) + ", \"step\": " + std::to_string(l.k) + ", \"t\": " + json_number(l.t) +
         ", \"reason\": " + json_string(l.reason) + ", \"step_back\": " + (l.k_back >= 0 ? std::to_string(l.k_back) : "null") +
         ", \"edges\": [";
    for (size_t e = 0; e < l.edges.size(); ++e) {
      j += (e == 0 ? "[" : ", [") + std::to_string(l.edges[e].first) + ", " + std::to_string(l.edges[e].second) + "]";
    }
    j += "]}";
  }
  j += r.losses.empty() ? "],\n" : "\n  ],\n";
  j += "  \"rejected\": {";
  for (int cause = 0; cause < kRejectCauses; ++cause) {
    j += std::string(cause == 0 ? "" : ", ") + "\"" + reject_name(static_cast<Reject>(cause)) + "\": " +
         std::to_string(r.rejected.count(static_cast<Reject>(cause)));
  }
  j += "},\n";
  j += "  \"pass\": " + std::string(r.pass() ? "true" : "false") + "\n}\n";
  std::ofstream out(fs::path(dir_) / "summary.json", std::ios::binary);
  out << j;
  if (!out) throw std::runtime_error(dir_ + "/summary.json: cannot write");
}

}  // namespace bsw
