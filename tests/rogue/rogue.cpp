// bsw_rogue: a stranger on the swarm's domain that publishes malformed samples on the topics of
// one agent and one leader, for the test dds.rogue_samples (tests/py/test_dds.py). Each round
// (--rate-hz) it sends, for the step after the newest it heard from the target agent, one sample
// per fault on each topic it attacks; every other field holds a plausible value that differs
// from the honest one (a position 10 m off, a rate 1 rad/s off), so that a receiver that used one
// would fly differently. Faults (the receivers' causes, bsw/sample_check.hpp):
//   non_finite            a NaN or an infinity in one field
//   non_unit_quaternion   the attitude scaled to norm 5
//   wrong_sender          the id field is not the topic's agent
//   step_outside_window   a step near the largest uint64, and one far in the past
//   stamp                 the stamp an hour ahead
//   invalid_value         an enum value v1 does not define, a formation scale of -1
// Topics: the target's state, truth and status, the leader's reference, and the swarm's command
// (an undefined kind only: on an open domain a well-formed command is obeyed from anyone; under
// --secure only the operator identity may publish one, tests/py/test_lan.py::TestLanSecurity).
// It starts once the target has flown --not-before seconds, ends --seconds later, and prints
// one line per topic:
//   rogue: <topic> sent N
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <mutex>
#include <optional>
#include <thread>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "bsw/agent_runtime.hpp"
#include "bsw/realtime.hpp"
#include "bsw/run_policy.hpp"
#include "bsw/sample_check.hpp"
#include "dds/convert.hpp"
#include "dds/node.hpp"

namespace {

using namespace bsw;
using namespace bsw::dds;

struct Options : NodeOptions {
  int target = 0;
  int leader = 0;
  double seconds = 5.0;
  double rate_hz = 50.0;
  double not_before = 0.0;
};

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr std::uint64_t kFarFuture = std::numeric_limits<std::uint64_t>::max() - 1;

class Rogue {
 public:
  Rogue(const Options& opt, const Scenario& s) : opt_(opt), s_(s), lockstep_(opt.timing() == Timing::lockstep), dds_(opt.participant("bsw_rogue")) {
    // Best-effort readers without liveliness (the status profile) match both clocks' writers
    // and never slow the swarm down.
    const char* quiet = profile(Topic::status, Timing::realtime, Endpoint::reader);
    state_r_ = dds_.reader_named<Topic::state>(topic_name(Topic::state, opt.target), quiet, [this](const Reader<v1::AgentState>& r) {
      std::lock_guard<std::mutex> lock(m_);
      r.take_each([&](const v1::AgentState& st) {
        if (honest(st.agent_id(), st.step(), st.stamp_s(), check_state(st, from_state(st))) && (!state_ || st.step() > state_->step())) state_ = st;
      });
    });
    truth_r_ = dds_.reader_named<Topic::truth>(topic_name(Topic::truth, opt.target), quiet, [this](const Reader<v1::SimTruth>& r) {
      std::lock_guard<std::mutex> lock(m_);
      r.take_each([&](const v1::SimTruth& t) {
        if (honest(t.agent_id(), t.step(), t.stamp_s(), check_value(from_truth(t))) && (!truth_ || t.step() > truth_->step())) truth_ = t;
      });
    });
    // Writers with the swarm's own profiles, so that every reader of these topics matches them.
    state_w_ = dds_.writer<Topic::state>(opt.target);
    truth_w_ = dds_.writer<Topic::truth>(opt.target);
    status_w_ = dds_.writer<Topic::status>(opt.target);
    ref_w_ = dds_.writer<Topic::reference>(opt.leader);
    cmd_w_ = dds_.writer<Topic::command>(kSwarmWide);
  }

  int run() {
    const auto period = std::chrono::duration<double>(1.0 / opt_.rate_hz);
    std::optional<std::chrono::steady_clock::time_point> t0;
    while (!shutdown_requested()) {
      std::optional<v1::AgentState> st;
      std::optional<v1::SimTruth> tr;
      {
        std::lock_guard<std::mutex> lock(m_);
        st = state_;
        tr = truth_;
      }
      if (st && tr && static_cast<double>(st->step()) >= opt_.not_before * s_.rates.control_hz) {
        if (!t0) {
          t0 = std::chrono::steady_clock::now();
          spdlog::info("rogue: heard agent {} at step {}; attacking for {} s", opt_.target, st->step(), opt_.seconds);
        }
        if (std::chrono::steady_clock::now() - *t0 > std::chrono::duration<double>(opt_.seconds)) break;
        round(*st, *tr);
      }
      std::this_thread::sleep_for(period);
    }
    // Reliable readers (lockstep) must get every rogue sample before this participant goes: the
    // test counts them (dds.rogue_samples).
    for (const bool acked : {state_w_.flush(5.0), truth_w_.flush(5.0), ref_w_.flush(5.0), cmd_w_.flush(5.0)}) {
      if (!acked) spdlog::warn("rogue: not every reader acknowledged every sample within 5 s");
    }
    for (const auto& [name, n] : {std::pair{"state", sent_state_}, {"truth", sent_truth_}, {"status", sent_status_},
                                  {"reference", sent_ref_}, {"command", sent_cmd_}}) {
      std::printf("rogue: %s sent %llu\n", name, static_cast<unsigned long long>(n));
    }
    std::fflush(stdout);
    return t0 ? 0 : 1;
  }

 private:
  /// Whether a sample on the target's topic is the target's own: this participant's readers also
  /// receive its own rogue samples, each of which fails the swarm's check.
  bool honest(std::uint64_t sender, std::uint64_t step, double stamp, std::optional<Reject> value) const {
    const std::int64_t k_end = end_step(opt_.duration > 0 ? opt_.duration : s_.duration_s, s_.rates.control_hz);
    return !value && !check_header(sender, step, stamp, opt_.target, StepWindow{0, k_end},
                                   StampRule{lockstep_, s_.rates.control_hz, unix_now_s()});
  }

  double stamp_of(std::uint64_t step) const { return lockstep_ ? tick_time(static_cast<std::int64_t>(step), s_.rates.control_hz) : unix_now_s(); }

  /// The steps a fault-free header would carry; the past one only once the run is far enough in.
  void round(const v1::AgentState& honest_state, const v1::SimTruth& honest_truth) {
    const std::uint64_t next = honest_state.step() + 1;
    const std::int64_t h = step_window_half_width(s_.rates.control_hz);
    const std::optional<std::uint64_t> past =
        static_cast<std::int64_t>(next) > 2 * h + 10 ? std::optional<std::uint64_t>(next - static_cast<std::uint64_t>(2 * h + 10)) : std::nullopt;
    const auto id = static_cast<std::uint32_t>(opt_.target);

    // Plausible values that differ from the honest ones.
    RigidBodyState x = from_truth(honest_truth);
    x.p_W += Vec3(10.0, 0.0, 0.0);
    x.omega_B += Vec3(1.0, 0.0, 0.0);
    NeighborBroadcast b = from_state(honest_state);
    b.omega_B += Vec3(1.0, 0.0, 0.0);
    b.accel_B += Vec3(0.0, 1.0, 0.0);

    const auto truth = [&](std::uint32_t sender, std::uint64_t step, double stamp, auto&& spoil) {
      fill_truth(truth_msg_, 0, step, stamp, x);
      truth_msg_.agent_id(sender);
      spoil(truth_msg_);
      truth_w_.write(truth_msg_);
      ++sent_truth_;
    };
    const auto state = [&](std::uint32_t sender, std::uint64_t step, double stamp, auto&& spoil) {
      fill_state(state_msg_, 0, step, stamp, x, b, v1::HEALTH_OK);
      state_msg_.agent_id(sender);
      spoil(state_msg_);
      state_w_.write(state_msg_);
      ++sent_state_;
    };
    const auto none = [](auto&) {};
    const double t = stamp_of(next);
    truth(id, next, t, [](v1::SimTruth& m) { m.position_W().x(kNaN); });
    truth(id, next, t, [](v1::SimTruth& m) { m.velocity_W().z(kInf); });
    truth(id, next, t, [](v1::SimTruth& m) {
      m.attitude_WB().qw(5.0 * m.attitude_WB().qw()), m.attitude_WB().qx(5.0 * m.attitude_WB().qx()),
          m.attitude_WB().qy(5.0 * m.attitude_WB().qy()), m.attitude_WB().qz(5.0 * m.attitude_WB().qz());
    });
    truth(id + 1000, next, t, none);
    truth(id, kFarFuture, t, none);
    if (past) truth(id, *past, stamp_of(*past), none);
    truth(id, next, t + 3600.0, none);

    state(id, next, t, [](v1::AgentState& m) { m.accel_B().z(kInf); });
    state(id, next, t, [](v1::AgentState& m) { m.omega_B().x(kNaN); });
    state(id, next, t, [](v1::AgentState& m) { m.attitude_WB().qw(5.0), m.attitude_WB().qx(0.0), m.attitude_WB().qy(0.0), m.attitude_WB().qz(0.0); });
    state(id + 1000, next, t, none);
    state(id, kFarFuture, t, none);
    if (past) state(id, *past, stamp_of(*past), none);
    state(id, next, t + 3600.0, none);
    state(id, next, t, [](v1::AgentState& m) { m.health(static_cast<v1::LoopHealth>(99)); });
    state(id, next, t, [](v1::AgentState& m) { m.health(v1::HEALTH_STOPPED); m.stamp_s(m.stamp_s() + 3600.0); });

    // Status: what the monitor judges liveness by.
    const auto status = [&](std::uint32_t sender, std::uint64_t step, double stamp, auto&& spoil) {
      v1::AgentStatus& m = status_msg_;
      m.agent_id(sender);
      m.step(step);
      m.stamp_s(stamp);
      m.health(v1::HEALTH_OK);
      m.loop_rate_hz(s_.rates.control_hz);
      m.missed_deadlines(0);
      m.steps_degraded(0);
      m.max_data_age_s(0.0);
      spoil(m);
      status_w_.write(m);
      ++sent_status_;
    };
    status(id, next, t, [](v1::AgentStatus& m) { m.loop_rate_hz(kNaN); });
    status(id + 1000, next, t, none);
    status(id, kFarFuture, t, none);
    status(id, next, t + 3600.0, none);
    status(id, next, t, [](v1::AgentStatus& m) { m.health(static_cast<v1::LoopHealth>(99)); });

    // The leader's reference: a plausible one is the honest agent's position 10 m off.
    LeaderReference r;
    r.p_W = x.p_W;
    r.q_WD = x.q_WB;
    const auto ref = [&](std::uint32_t sender, std::uint64_t step, double stamp, double scale, auto&& spoil) {
      fill_reference(ref_msg_, 0, step, stamp, r, scale, 0);
      ref_msg_.leader_id(sender);
      spoil(ref_msg_);
      ref_w_.write(ref_msg_);
      ++sent_ref_;
    };
    const auto lid = static_cast<std::uint32_t>(opt_.leader);
    ref(lid, next, t, 1.0, [](v1::LeaderReference& m) { m.accel_W().y(kNaN); });
    ref(lid, next, t, 1.0, [](v1::LeaderReference& m) { m.attitude_WD().qw(5.0), m.attitude_WD().qx(0.0), m.attitude_WD().qy(0.0), m.attitude_WD().qz(0.0); });
    ref(lid + 1000, next, t, 1.0, none);
    ref(lid, kFarFuture, t, 1.0, none);
    ref(lid, next, t + 3600.0, 1.0, none);
    ref(lid, next, t, -1.0, none);

    // A command kind v1 does not define, newer than any operator's.
    v1::SwarmCommand c;
    c.sequence_number(std::numeric_limits<std::uint32_t>::max());
    c.kind(static_cast<v1::CommandKind>(77));
    c.effective_step(next);
    cmd_w_.write(c);
    ++sent_cmd_;
  }

  Options opt_;
  const Scenario& s_;
  bool lockstep_;
  std::mutex m_;
  std::optional<v1::AgentState> state_;
  std::optional<v1::SimTruth> truth_;
  Reader<v1::AgentState> state_r_;
  Reader<v1::SimTruth> truth_r_;
  Writer<v1::AgentState> state_w_;
  Writer<v1::SimTruth> truth_w_;
  Writer<v1::AgentStatus> status_w_;
  Writer<v1::LeaderReference> ref_w_;
  Writer<v1::SwarmCommand> cmd_w_;
  v1::SimTruth truth_msg_;
  v1::AgentState state_msg_;
  v1::AgentStatus status_msg_;
  v1::LeaderReference ref_msg_;
  std::uint64_t sent_state_ = 0, sent_truth_ = 0, sent_status_ = 0, sent_ref_ = 0, sent_cmd_ = 0;
  Participant dds_;  // last: destroyed first
};

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  CLI::App app{"A stranger on the swarm's domain that publishes malformed samples on one agent's and one leader's topics (tests only)."};
  app.add_option("--target", opt.target, "The agent whose state, truth and status topics it attacks")->required();
  app.add_option("--leader", opt.leader, "The leader agent whose reference topic it attacks")->required();
  app.add_option("--seconds", opt.seconds, "Attack for this long [s] after first hearing the target")->check(CLI::PositiveNumber);
  app.add_option("--not-before", opt.not_before, "Start once the target has flown this long [s]")->check(CLI::NonNegativeNumber);
  app.add_option("--rate-hz", opt.rate_hz, "Rounds of samples per second")->check(CLI::Range(0.1, 1000.0));
  add_node_options(app, opt, "The swarm's clock (sim: lockstep; real)", "The run's duration [s] (default: the scenario's), which bounds the target's steps");
  app.add_option("--identity", opt.identity, "With --secure: the identity it holds (default: agent<target>)");
  BSW_CLI_PARSE(app, argc, argv);
  if (opt.identity.empty()) opt.identity = agent_identity(opt.target);
  bsw::Scenario s;
  if (!start_node(opt, &s)) return kExitRefused;
  return run_guarded("rogue", [&] { return Rogue(opt, s).run(); });
}
