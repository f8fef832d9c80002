// The run policy (run_policy.hpp), the link's stale rule (link.hpp) and the reference generator
// with the operator's commands (reference.hpp): the rules the simulator and the monitor share.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "bsw/link.hpp"
#include "bsw/reference.hpp"
#include "bsw/run_policy.hpp"
#include "bsw/scenario.hpp"
#include "bsw/simulator.hpp"

using namespace bsw;

namespace {
const std::string kDir = std::string(BSW_SOURCE_DIR) + "/scenarios/";

/// Feeds agent i's truth and a running status at every step in [from, to], at a wall time that
/// advances one period per step from t0.
void fly(SwarmTracker& tr, size_t i, std::int64_t from, std::int64_t to, double t0, double hz = 1000.0) {
  for (std::int64_t k = from; k <= to; ++k) {
    RigidBodyState x;
    x.p_W = Vec3(static_cast<double>(i), 0.001 * static_cast<double>(k), 0.0);
    tr.on_truth(i, k, x, t0 + static_cast<double>(k - from) / hz);
  }
  tr.on_status(i, to, SwarmTracker::Report::running, t0 + static_cast<double>(to - from) / hz);
}

void references(SwarmTracker& tr, std::int64_t to) {
  for (std::int64_t k = 0; k <= to; ++k) tr.on_reference(k, Quat::Identity(), 0.0);
}
}  // namespace

TEST_CASE("TickSchedule: log ticks and phase ends by tick and the last tick", "[policy]") {
  const Scenario s = load_scenario(kDir + "square.yaml");  // 1 kHz, phases ending at 40, 80, ... s
  const TickSchedule t(s, 45.0, 100.0);
  CHECK(t.end() == 45000);
  CHECK(t.log_every() == 10);
  CHECK(t.next(0) == 0);
  CHECK(t.next(1) == 10);
  CHECK(t.next(39991) == 40000);
  CHECK(t.phase_end(40000));
  CHECK_FALSE(t.phase_end(40010));
  CHECK(t.next(45000) == 45000);
  CHECK(t.next(45001) == 45001);  // past the end
  CHECK_FALSE(t.needed(45010));
  // A rate that does not divide the control rate is refused, in one place.
  CHECK_THROWS_AS(TickSchedule(s, 10.0, 300.0), std::invalid_argument);
  CHECK_NOTHROW(check_log_rate(1000.0, 250.0));
  CHECK(end_step(210.0, 1000.0) == 210000);
}

TEST_CASE("Link: one stale rule: the newest data at or before the step in any order", "[link]") {
  CHECK(usable_at(10, 10, 5));
  CHECK(usable_at(5, 10, 5));
  CHECK_FALSE(usable_at(4, 10, 5));
  CHECK_FALSE(usable_at(11, 10, 5));  // from the future (a neighbour ahead): not yet
  LinkParams p;
  p.max_age_periods = 3;
  Link l(p);
  RigidBodyState x;
  NeighborBroadcast m;
  CHECK_FALSE(l.use(0).has_value());  // nothing yet
  for (std::int64_t k : {0, 2, 1}) {  // out of order
    x.p_W.x() = static_cast<double>(k);
    l.deliver_truth(k, x);
    l.deliver_broadcast(k, m);
  }
  auto u = l.use(1);
  REQUIRE(u.has_value());
  CHECK(u->truth.step == 1);
  CHECK(u->truth.value->p_W.x() == 1.0);
  u = l.use(5);  // step 2's data is 3 periods old: still usable
  REQUIRE(u.has_value());
  CHECK(u->truth.step == 2);
  CHECK_FALSE(l.use(6).has_value());  // 4 periods old: missing
  u = l.use(2);
  REQUIRE(u.has_value());
  CHECK(u->truth.value->p_W.x() == 2.0);
  // A truth without its broadcast is not usable either.
  x.p_W.x() = 7.0;
  l.deliver_truth(7, x);
  CHECK_FALSE(l.use(7).has_value());
  l.deliver_broadcast(7, m);
  REQUIRE(l.use(7).has_value());
  CHECK(l.use(7)->truth.step == 7);
  // A repeat replaces.
  x.p_W.x() = 70.0;
  l.deliver_truth(7, x);
  CHECK(l.use(7)->truth.value->p_W.x() == 70.0);
  // A sender ahead of its receiver: step 8 has arrived, step 7 still uses step 7's data.
  l.deliver_truth(8, x), l.deliver_broadcast(8, m);
  CHECK(l.use(7)->truth.step == 7);
  CHECK(l.use(8)->truth.step == 8);
  // A long run (the slots are reused), then a gap: the last delivery is used while usable.
  for (std::int64_t k = 9; k < 1000; ++k) {
    x.p_W.x() = static_cast<double>(k);
    l.deliver_truth(k, x), l.deliver_broadcast(k, m);
  }
  CHECK(l.use(999)->truth.step == 999);
  CHECK(l.use(1002)->truth.step == 999);
  CHECK(l.use(1002)->truth.value->p_W.x() == 999.0);
  CHECK_FALSE(l.use(1003).has_value());
  // A late sample older than what holds its slot is dropped; a sample far from any step asked
  // for is never mistaken for one (its slot says its step).
  x.p_W.x() = -1.0;
  l.deliver_truth(990, x);  // its slot holds step 998
  CHECK(l.use(998)->truth.value->p_W.x() == 998.0);
  CHECK_FALSE(l.use(990).has_value());
  CHECK_FALSE(l.use(2000).has_value());
}

TEST_CASE("Link: a stale limit beyond the slots' default still keeps every usable step", "[link]") {
  LinkParams p;
  p.max_age_periods = 40;
  Link l(p);
  RigidBodyState x;
  const NeighborBroadcast m;
  for (std::int64_t k = 0; k <= 100; ++k) {
    x.p_W.x() = static_cast<double>(k);
    l.deliver_truth(k, x), l.deliver_broadcast(k, m);
  }
  CHECK(l.use(140)->truth.step == 100);  // 40 periods old
  CHECK_FALSE(l.use(141).has_value());
  // An older step still in its slot is found at its own step.
  CHECK(l.use(60)->truth.step == 60);
  CHECK(l.use(61)->truth.step == 61);
}

TEST_CASE("SwarmTracker: a whole run with every agent is completed with each agent present in each sample", "[policy]") {
  const Scenario s = load_scenario(kDir + "square.yaml");
  const TickSchedule ticks(s, 2.0, 100.0);
  for (const bool lockstep : {true, false}) {
    SwarmTracker tr(s, ticks, lockstep);
    std::vector<SwarmTracker::Sample> out;
    CHECK_FALSE(tr.poll(0.0, &out).has_value());  // nobody heard yet
    references(tr, 2000);
    for (size_t i = 0; i < 4; ++i) fly(tr, i, 0, 2000, 0.0);
    const auto o = tr.poll(2.0, &out);
    REQUIRE(o.has_value());
    CHECK(*o == Outcome::completed);
    REQUIRE(out.size() == 201);  // every 10th step of 2000, both ends
    CHECK(out.back().k == 2000);
    CHECK(out.back().last);
    for (const auto& smp : out) {
      for (size_t i = 0; i < 4; ++i) REQUIRE(smp.present[i]);
      REQUIRE(smp.x[2].p_W.y() == 0.001 * static_cast<double>(smp.k));  // the exact truth of the tick
    }
    CHECK(tr.losses().empty());
  }
}

TEST_CASE("SwarmTracker: an agent that falls silent in real time leaves a gap and makes the run lost", "[policy]") {
  const Scenario s = load_scenario(kDir + "square.yaml");
  const TickSchedule ticks(s, 6.0, 100.0);
  SwarmTracker tr(s, ticks, false);
  std::vector<SwarmTracker::Sample> out;
  // GIVEN four agents flying until 1 s, then agent index 2 (id 3) silent while the others go on
  for (size_t i = 0; i < 4; ++i) fly(tr, i, 0, 1000, 0.0);
  CHECK_FALSE(tr.poll(1.0, &out).has_value());
  for (size_t i : {0, 1, 3}) fly(tr, i, 1001, 1500, 1.001);
  // WHEN less than the liveness timeout has passed, the silent agent still holds the ticks back
  CHECK_FALSE(tr.poll(1.5, &out).has_value());
  CHECK(out.back().k == 1000);
  CHECK(tr.alive_count(1.5) == 4);
  // THEN past it, the others are sampled without it: present for max_age steps, then absent
  // (polled every 0.1 s, as the monitor polls; it is silent from 1 s + the liveness timeout).
  std::optional<Outcome> o;
  for (std::int64_t k = 1501; k <= 6000 && !o; k += 100) {
    for (size_t i : {0, 1, 3}) fly(tr, i, k, std::min<std::int64_t>(k + 99, 6000), 0.001 * static_cast<double>(k));
    const double now = 0.001 * static_cast<double>(std::min<std::int64_t>(k + 99, 6000));
    CHECK(tr.alive(2, now) == (now < 1.0 + kLivenessTimeout_s - 0.05));
    o = tr.poll(now, &out);
  }
  REQUIRE(o.has_value());
  CHECK(*o == Outcome::lost);
  CHECK(tr.alive_count(6.0) == 3);
  REQUIRE(tr.losses().size() == 1);
  CHECK(tr.losses()[0].agent_id == 3);
  CHECK(tr.losses()[0].reason == "silent");
  CHECK(tr.losses()[0].k == 1010);  // the first sampled tick more than 5 steps after its last truth
  CHECK(tr.losses()[0].k_back == -1);
  for (const auto& smp : out) {
    REQUIRE(smp.present[0]);
    REQUIRE(smp.present[2] == (smp.k <= 1005));
  }
  CHECK(out.back().k == 6000);
}

TEST_CASE("SwarmTracker: a lost agent stalls a lockstep and the run ends lost after the stall timeout", "[policy]") {
  const Scenario s = load_scenario(kDir + "square.yaml");
  const TickSchedule ticks(s, 60.0, 100.0);
  SwarmTracker tr(s, ticks, true);
  std::vector<SwarmTracker::Sample> out;
  references(tr, 2700);
  for (size_t i = 0; i < 4; ++i) fly(tr, i, 0, 2600, 0.0);  // agent index 1 dies at step 2600
  for (size_t i : {0, 2, 3}) fly(tr, i, 2601, 2601, 2.6);   // the others cannot go further
  double now = 2.7;
  CHECK_FALSE(tr.poll(now, &out).has_value());
  CHECK(out.back().k == 2600);
  // The waiting agents keep publishing their status: alive, but no tick can be sampled.
  std::optional<Outcome> o;
  double ended = 0.0;
  for (; now < 30.0 && !o; now += 0.5) {
    for (size_t i : {0, 2, 3}) tr.on_status(i, 2601, SwarmTracker::Report::running, now);
    CHECK(tr.alive(1, now) == (now - 2.6 < kLivenessTimeout_s));
    o = tr.poll(now, &out);
    ended = now;
  }
  REQUIRE(o.has_value());
  CHECK(*o == Outcome::lost);
  // The last sample was taken at 2.7 s; the agent was lost from 2.6 + 2 s (liveness); the run
  // ends at the first poll kStallTimeout_s after the last sample.
  CHECK(ended > 2.7 + kStallTimeout_s);
  CHECK(ended <= 2.7 + kStallTimeout_s + 0.5);
  REQUIRE(tr.losses().size() == 1);
  CHECK(tr.losses()[0].agent_id == 2);
  CHECK(out.back().k == 2600);
}

TEST_CASE("SwarmTracker: landed agents end the run at their last step as landed", "[policy]") {
  const Scenario s = load_scenario(kDir + "square.yaml");
  const TickSchedule ticks(s, 10.0, 100.0);
  for (const bool lockstep : {true, false}) {
    SwarmTracker tr(s, ticks, lockstep);
    std::vector<SwarmTracker::Sample> out;
    references(tr, 5005);
    for (size_t i = 0; i < 4; ++i) {
      fly(tr, i, 0, 5005, 0.0);
      tr.on_status(i, 5005, SwarmTracker::Report::landed, 5.1);
    }
    std::optional<Outcome> o = tr.poll(5.2, &out);
    if (!o) o = tr.poll(5.2 + kLivenessTimeout_s, &out);  // they are gone
    REQUIRE(o.has_value());
    CHECK(*o == Outcome::landed);
    CHECK(out.back().k == 5005);  // not a logged tick: taken as the last sample
    CHECK(out.back().last);
    CHECK(tr.losses().empty());
  }
}

TEST_CASE("SwarmTracker: a real-time run whose last best-effort sample was lost still completes", "[policy]") {
  // The final status says each agent reached the last step; its truth of the step before stands
  // in for the lost one (extrapolated), instead of waiting for a sample that never comes.
  const Scenario s = load_scenario(kDir + "square.yaml");
  const TickSchedule ticks(s, 3.0, 100.0);
  SwarmTracker tr(s, ticks, false);
  std::vector<SwarmTracker::Sample> out;
  for (size_t i = 0; i < 4; ++i) {
    fly(tr, i, 0, 2999, 0.0);
    tr.on_status(i, 3000, SwarmTracker::Report::stopped, 3.0);
  }
  const auto o = tr.poll(3.0, &out);
  REQUIRE(o.has_value());
  CHECK(*o == Outcome::completed);
  CHECK(out.back().k == 3000);
  CHECK(out.back().present[1]);
  CHECK(out.back().x[1].p_W.y() == Approx(2.999));  // at rest in y in this synthetic feed
}

TEST_CASE("SwarmTracker: a silent swarm ends the same way under both clocks: lost", "[policy]") {
  const Scenario s = load_scenario(kDir + "square.yaml");
  const TickSchedule ticks(s, 60.0, 100.0);
  for (const bool lockstep : {true, false}) {
    SwarmTracker tr(s, ticks, lockstep);
    std::vector<SwarmTracker::Sample> out;
    references(tr, 1000);
    for (size_t i = 0; i < 4; ++i) fly(tr, i, 0, 1000, 0.0);
    CHECK_FALSE(tr.poll(1.0, &out).has_value());
    // Polled every 0.1 s, as the monitor polls: everyone silent from 1 s + the liveness timeout,
    // and the judge waits kSwarmSilenceTimeout_s from the last it heard (its own link may be cut).
    std::optional<Outcome> o;
    double ended = 1.0;
    while (!o && ended < 20.0) o = tr.poll(ended += 0.1, &out);
    REQUIRE(o.has_value());
    CHECK(*o == Outcome::lost);
    CHECK(ended == Approx(1.0 + kSwarmSilenceTimeout_s).margin(0.11));
    CHECK(tr.losses().size() == 4);
  }
}

TEST_CASE("SwarmTracker: a swarm silent for 5 s as behind a cut of the judge's link is sampled again when heard", "[policy]") {
  const Scenario s = load_scenario(kDir + "square.yaml");
  const TickSchedule ticks(s, 12.0, 10.0);  // ticks every 100 steps
  SwarmTracker tr(s, ticks, false);
  std::vector<SwarmTracker::Sample> out;
  for (size_t i = 0; i < 4; ++i) fly(tr, i, 0, 1000, 0.0);
  CHECK_FALSE(tr.poll(1.0, &out).has_value());
  // Nothing reaches the judge from 1 s to 6 s; it keeps waiting.
  for (double now = 1.1; now < 6.0; now += 0.1) REQUIRE_FALSE(tr.poll(now, &out).has_value());
  CHECK(out.back().k == 1000);
  // The link is back: the agents, which flew on, are heard from step 6000.
  for (size_t i = 0; i < 4; ++i) fly(tr, i, 6000, 12000, 6.0);
  const auto o = tr.poll(12.0, &out);
  REQUIRE(o.has_value());
  CHECK(*o == Outcome::lost);  // the samples of the silence lack everyone: said, not hidden
  REQUIRE(tr.losses().size() == 4);
  for (const AgentLoss& l : tr.losses()) {
    CHECK(l.k == 1100);
    CHECK(l.k_back == 6000);
  }
  CHECK(out.back().k == 12000);
  for (size_t i = 0; i < 4; ++i) CHECK(out.back().present[i]);
}

TEST_CASE("SwarmTracker: the judge's own stall is not the swarm's silence", "[policy]") {
  // The monitor starved of CPU for 3 s (32 agents under SCHED_FIFO on 2 cores): when it runs
  // again, its listeners deliver what the agents sent meanwhile, one agent after the other. No
  // agent is lost for it, and no tick is taken without an agent that is merely late.
  const Scenario s = load_scenario(kDir + "square.yaml");
  const TickSchedule ticks(s, 10.0, 100.0);
  for (const bool lockstep : {false, true}) {
    SwarmTracker tr(s, ticks, lockstep);
    std::vector<SwarmTracker::Sample> out;
    references(tr, 10000);
    for (size_t i = 0; i < 4; ++i) fly(tr, i, 0, 1000, 0.0);
    CHECK_FALSE(tr.poll(1.0, &out).has_value());
    // 3 s later the judge polls before any listener has run: everyone looks 3 s old.
    CHECK_FALSE(tr.poll(4.0, &out).has_value());
    CHECK(tr.alive_count(4.0) == 4);
    // Then the backlog arrives at once (stamps a microsecond apart): agents 0 and 1 up to step
    // 4000 first, 2 and 3 50 ms later.
    fly(tr, 0, 1001, 4000, 4.001, 1e6), fly(tr, 1, 1001, 4000, 4.001, 1e6);
    CHECK_FALSE(tr.poll(4.05, &out).has_value());
    CHECK(out.back().k == 1000);  // held back by the late ones
    fly(tr, 2, 1001, 4000, 4.06, 1e6), fly(tr, 3, 1001, 4000, 4.06, 1e6);
    for (size_t i = 0; i < 4; ++i) fly(tr, i, 4001, 10000, 4.1);
    std::optional<Outcome> o;
    for (double t = 4.1; !o && t < 12.0; t += 0.1) o = tr.poll(t, &out);
    REQUIRE(o.has_value());
    CHECK(*o == Outcome::completed);
    CHECK(tr.losses().empty());
    for (const auto& smp : out) {
      for (size_t i = 0; i < 4; ++i) REQUIRE(smp.present[i]);
    }
  }
}

TEST_CASE("ReferenceGenerator: HOLD freezes the schedule and RESUME continues it and LAND is final", "[reference][commands]") {
  const Scenario s = load_scenario(kDir + "square.yaml");
  ReferenceGenerator g(s.schedule, 1000.0);
  g.command({OperatorCommand::hold, 1000});
  g.command({OperatorCommand::resume, 3000});
  g.command({OperatorCommand::land, 4000});
  g.command({OperatorCommand::resume, 5000});  // after LAND: ignored
  ReferenceGenerator::Step st;
  for (std::int64_t k = 0; k <= 6000; ++k) {
    st = g.next(k);
    if (k == 999) CHECK(!st.held);
    if (k == 1000 || k == 2999) {
      CHECK(st.held);
      CHECK(st.schedule_t == 1.0);
      const LeaderReference r = st.leader(Vec3(1, 0, 0));
      CHECK(r.v_W == Vec3::Zero());  // frozen: at rest
      CHECK(r.p_W == leader_reference(evaluate(s.schedule, 1.0), Vec3(1, 0, 0)).p_W);
    }
    if (k == 3500) CHECK(st.schedule_t == 1.5);  // continued from where it was held
  }
  CHECK(st.held);
  CHECK(st.schedule_t == 2.0);
  CHECK(g.landed_at() == 4000);
  CHECK(parse_timed_command("hold@60", 1000.0).step == 60000);
  CHECK(parse_timed_command("land@0.5", 200.0).kind == OperatorCommand::land);
  CHECK_THROWS_AS(parse_timed_command("jump@3", 1000.0), std::invalid_argument);
  CHECK_THROWS_AS(parse_timed_command("hold@", 1000.0), std::invalid_argument);
  CHECK_THROWS_AS(parse_timed_command("hold@-1", 1000.0), std::invalid_argument);
  CHECK_THROWS_AS(parse_timed_command("hold", 1000.0), std::invalid_argument);
}

TEST_CASE("simulate: a LAND ends the run 20 s later as landed and never as 'every phase passed'", "[simulation][commands]") {
  const Scenario s = load_scenario(kDir + "square.yaml");
  SimOptions opt;
  opt.duration_s = 40.0;
  opt.commands = {parse_timed_command("land@30", s.rates.control_hz)};
  const RunSummary r = simulate(s, opt);
  CHECK(r.outcome == Outcome::landed);
  CHECK(r.t_end == 40.0);  // 30 s + 20 s of settling is past the end: the agents stop at the end
  CHECK_FALSE(r.pass());
  CHECK(exit_status(r) == 5);
  opt.duration_s = 80.0;
  opt.commands = {parse_timed_command("hold@5", s.rates.control_hz), parse_timed_command("land@10", s.rates.control_hz)};
  const RunSummary q = simulate(s, opt);
  CHECK(q.outcome == Outcome::landed);
  CHECK(q.t_end == 30.0);
  CHECK(q.control_steps == 30000);
  CHECK_FALSE(q.phases[0].measured);  // acquisition ends at 40 s: not reached
  CHECK(q.final.measured);
  CHECK(q.final.t_end == 30.0);
  // Without commands the same run completes and passes.
  opt.commands.clear();
  const RunSummary c = simulate(s, opt);
  CHECK(c.outcome == Outcome::completed);
  CHECK(exit_status(c) == (c.pass() ? 0 : 1));
}

TEST_CASE("SwarmTracker: agents not yet heard hold a lockstep back and real time for the join timeout", "[policy]") {
  const Scenario s = load_scenario(kDir + "square.yaml");
  const TickSchedule ticks(s, 2.0, 100.0);
  {
    SwarmTracker tr(s, ticks, true);
    std::vector<SwarmTracker::Sample> out;
    references(tr, 10);
    fly(tr, 0, 0, 0, 0.0);  // agent 1 is up and waits; the others are still starting
    for (double now = 0.0; now < 30.0; now += 0.5) {
      tr.on_status(0, 0, SwarmTracker::Report::running, now);
      REQUIRE_FALSE(tr.poll(now, &out).has_value());
    }
    CHECK(out.empty());  // no sample, and nobody declared lost while the swarm starts
    CHECK(tr.losses().empty());
  }
  {
    SwarmTracker tr(s, ticks, false);
    std::vector<SwarmTracker::Sample> out;
    for (size_t i : {0, 1, 2}) fly(tr, i, 0, 2000, 0.0);  // agent index 3 never comes
    const auto heartbeat = [&](double now) {
      for (size_t i : {0, 1, 2}) tr.on_status(i, 2000, SwarmTracker::Report::running, now);
    };
    heartbeat(kJoinTimeout_s - 0.6);
    CHECK_FALSE(tr.poll(kJoinTimeout_s - 0.5, &out).has_value());
    CHECK(out.empty());
    heartbeat(kJoinTimeout_s + 0.4);
    const auto o = tr.poll(kJoinTimeout_s + 0.5, &out);
    REQUIRE(o.has_value());
    CHECK(*o == Outcome::lost);
    REQUIRE(tr.losses().size() == 1);
    CHECK(tr.losses()[0].agent_id == 4);
    CHECK(tr.losses()[0].reason == "never heard");
    CHECK(tr.losses()[0].k == 0);
  }
  {
    // Waiting for a common start: three agents announce step 0 for 20 s, the fourth is discovered
    // late. Nobody is late before the swarm flies, and the join clock starts when it does.
    SwarmTracker tr(s, ticks, false);
    std::vector<SwarmTracker::Sample> out;
    for (size_t i : {0, 1, 2}) fly(tr, i, 0, 0, 0.0);
    for (double now = 0.0; now < 20.0; now += 0.5) {
      for (size_t i : {0, 1, 2}) tr.on_status(i, 0, SwarmTracker::Report::running, now);
      REQUIRE_FALSE(tr.poll(now, &out).has_value());
    }
    CHECK(out.empty());
    CHECK(tr.losses().empty());
    for (size_t i : {0, 1, 2}) fly(tr, i, 1, 2000, 20.0);  // the swarm flies from 20 s
    for (double now = 20.5; now < 20.0 + kJoinTimeout_s - 0.1; now += 0.5) {
      for (size_t i : {0, 1, 2}) tr.on_status(i, 2000, SwarmTracker::Report::running, now);
      REQUIRE_FALSE(tr.poll(now, &out).has_value());
    }
    CHECK(out.empty());  // still held back for the fourth
    fly(tr, 3, 0, 2000, 24.0);  // it comes 4 s into the flight: joined in time
    const auto o = tr.poll(24.5, &out);
    REQUIRE(o.has_value());
    CHECK(*o == Outcome::completed);
    CHECK(tr.losses().empty());
    REQUIRE(out.size() == 201);  // ticks 0, 10, ..., 2000
    for (const auto& smp : out) CHECK(std::count(smp.present.begin(), smp.present.end(), true) == 4);
  }
}

TEST_CASE("Liveness: silent for kLivenessTimeout_s is lost and the judge's own stall counts kStatusPeriod_s", "[policy]") {
  Liveness live(2);
  CHECK_FALSE(live.alive(0, 0.0));  // never heard: not yet alive
  live.heard(0, 1.0);
  live.heard(1, 1.0);
  // Polled every 0.1 s, source 1 heard throughout, source 0 silent: lost after 2 s, not before.
  double t = 1.0;
  double lost_at = -1.0;
  for (; t < 5.0; t += 0.1) {
    live.heard(1, t);
    CHECK(live.poll(t) < 1e-12);  // no stall
    if (lost_at < 0.0 && !live.alive(0, t)) lost_at = t;
  }
  CHECK(lost_at == Approx(1.0 + kLivenessTimeout_s).margin(0.101));
  CHECK(live.alive(1, t));
  CHECK(live.last_heard(0) == 1.0);
  // A judge that stalls 10 s between two polls counts kStatusPeriod_s of it: nobody lost for it.
  Liveness again(1);
  again.heard(0, 0.0);
  again.poll(0.0);
  CHECK(again.poll(10.0) == Approx(10.0 - kStatusPeriod_s));
  CHECK(again.silence(0, 10.0) == Approx(kStatusPeriod_s));
  CHECK(again.alive(0, 10.0));
}

namespace {
/// Polls `w` every 0.1 s from t0 to t1, peer 1 heard throughout; the first event of peer 0 and
/// when it came (-1: none).
std::pair<PeerWatch::Event, double> watch(PeerWatch& w, double t0, double t1, bool step_here) {
  for (double t = t0; t < t1; t += 0.1) {
    w.heard(1, t);
    w.poll(t);
    if (const auto ev = w.judge(0, t, step_here); ev != PeerWatch::Event::none) return {ev, t};
    REQUIRE(w.judge(1, t, step_here) == PeerWatch::Event::none);
  }
  return {PeerWatch::Event::none, -1.0};
}
}  // namespace

TEST_CASE("PeerWatch: lost after kLivenessTimeout_s of silence or at a status that says stopped early and back when alive again", "[policy]") {
  using Ev = PeerWatch::Event;
  SECTION("real time: silence, then heard again") {
    PeerWatch w(2, false);
    CHECK(watch(w, 0.0, 1.0, false).first == Ev::none);  // never heard: neither alive nor lost
    w.heard(0, 1.0);
    const auto [ev, t] = watch(w, 1.0, 6.0, false);
    CHECK(ev == Ev::lost);
    CHECK(t == Approx(1.0 + kLivenessTimeout_s).margin(0.101));
    CHECK(w.lost(0));
    CHECK_FALSE(w.waited_for(0));
    CHECK(w.lost_at(0) == t);
    CHECK(watch(w, t, t + 1.0, false).first == Ev::none);  // said once
    w.heard(0, t + 1.0);
    CHECK(w.judge(0, t + 1.0, false) == Ev::back);
    CHECK(w.waited_for(0));
  }
  SECTION("lockstep: not lost while it gave the step at hand; back only from a step whose data came") {
    PeerWatch w(2, true);
    w.heard(0, 0.0);
    CHECK(watch(w, 0.0, 5.0, true).first == Ev::none);  // silent 5 s, but the step at hand is here
    const auto [ev, t] = watch(w, 5.0, 6.0, false);
    CHECK(ev == Ev::lost);
    CHECK(t == Approx(5.0).margin(0.101));
    w.heard(0, 6.0);                               // alive again, its data of the step at hand not here
    CHECK(w.judge(0, 6.0, false) == Ev::none);
    CHECK(w.lost(0));
    CHECK(w.judge(0, 6.1, true) == Ev::back);
  }
  SECTION("a status: stopped early is lost at once; finished is never lost, never waited for") {
    PeerWatch w(2, false);
    w.heard(0, 0.0);
    w.status(0, true, false);
    CHECK(w.judge(0, 0.1, false) == Ev::stopped);
    w.status(0, false, false);  // a later status that does not say so
    w.heard(0, 0.2);
    CHECK(w.judge(0, 0.2, false) == Ev::back);
    w.status(0, false, true);
    CHECK_FALSE(w.waited_for(0));
    CHECK(watch(w, 0.3, 10.0, false).first == Ev::none);
    CHECK_FALSE(w.lost(0));
    w.status(0, false, false);  // finished is for good
    CHECK(w.finished(0));
  }
  SECTION("mark_lost: a replacement that heard nothing of a peer") {
    PeerWatch w(2, true);
    w.mark_lost(0, 3.0);
    CHECK(w.lost(0));
    CHECK(w.lost_at(0) == 3.0);
    CHECK(w.judge(0, 3.1, true) == Ev::none);  // never heard: not back
    w.heard(0, 3.2);
    CHECK(w.judge(0, 3.2, true) == Ev::back);
  }
}

TEST_CASE("SwarmTracker: a lockstep flies on without a lost agent and it is back when a replacement joins", "[policy]") {
  const Scenario s = load_scenario(kDir + "square.yaml");
  const TickSchedule ticks(s, 60.0, 100.0);
  SwarmTracker tr(s, ticks, true);
  std::vector<SwarmTracker::Sample> out;
  references(tr, 6000);
  for (size_t i = 0; i < 4; ++i) fly(tr, i, 0, 2600, 0.0);  // agent index 1 (id 2) dies at step 2600
  // The others fly on without it (its neighbours found it lost): steps 2601 to 3490 over 3 s.
  double now = 2.6;
  for (std::int64_t k = 2601; k <= 3490; k += 10) {
    now += 3.0 / 89.0;
    for (size_t i : {0, 2, 3}) fly(tr, i, k, std::min<std::int64_t>(k + 9, 3490), now);
    CHECK_FALSE(tr.poll(now, &out).has_value());
  }
  CHECK(out.back().k == 3490);  // sampled without waiting for it
  CHECK_FALSE(out.back().present[1]);
  CHECK(out.back().present[0]);
  // A replacement joins at step 3500 and flies with the others to the end.
  for (std::int64_t k = 3491; k <= 6000; k += 10) {
    now += 0.01;
    for (size_t i : {0, 2, 3}) fly(tr, i, k, std::min<std::int64_t>(k + 9, 6000), now);
    if (k + 9 >= 3500) fly(tr, 1, std::max<std::int64_t>(k, 3500), std::min<std::int64_t>(k + 9, 6000), now);
    if (const auto o = tr.poll(now, &out)) {
      CHECK(*o == Outcome::lost);  // an agent was missing from samples it should have been in
      break;
    }
  }
  CHECK(out.back().k == 6000);
  CHECK(out.back().present[1]);
  REQUIRE(tr.losses().size() == 1);
  const AgentLoss& l = tr.losses()[0];
  CHECK(l.agent_id == 2);
  CHECK(l.k > 2600);
  CHECK(l.k < 3490);  // found missing once silent for kLivenessTimeout_s, while the others flew on
  CHECK(l.k_back == 3500);
  CHECK(l.edges == std::vector<std::pair<int, int>>{{1, 2}, {2, 3}, {2, 4}});
}

TEST_CASE("ActuatorRows: logged ticks in order each once every agent sent it or once the recorder is patience ticks past it", "[policy]") {
  const Scenario s = load_scenario(kDir + "square.yaml");
  const TickSchedule ticks(s, 1.0, 100.0);  // ticks every 10 steps, the last 1000
  ActuatorRows rows(ticks, 4, 50);
  std::vector<ActuatorRows::Row> out;
  const auto sample = [](double tilt) {
    ActuatorSample a;
    a.tilt_rad = tilt;
    return a;
  };
  // Tick 10 complete, from any order of agents; tick 20 with agent 3 (index 2) missing.
  for (const size_t i : {3u, 0u, 2u, 1u}) rows.add(i, 10, sample(0.1 * static_cast<double>(i)));
  for (const size_t i : {0u, 1u, 3u}) rows.add(i, 20, sample(0.2));
  rows.add(0, 15, sample(1.0));    // not a logged tick: ignored
  rows.add(0, 1000, sample(1.0));  // the run's last tick: no command follows it, ignored
  rows.add(7, 30, sample(1.0));    // no such agent: ignored
  rows.take(10, &out);
  REQUIRE(out.size() == 1);
  CHECK(out[0].k == 10);
  for (size_t i = 0; i < 4; ++i) CHECK(out[0].a[i]->tilt_rad == 0.1 * static_cast<double>(i));
  CHECK_FALSE(rows.complete_before(1000));
  rows.take(69, &out);  // tick 20 waits for agent 3 until the recorder is at 70
  CHECK(out.size() == 1);
  rows.take(70, &out);
  REQUIRE(out.size() == 2);
  CHECK(out[1].k == 20);
  CHECK_FALSE(out[1].a[2].has_value());
  CHECK(out[1].a[3]->tilt_rad == 0.2);
  rows.add(2, 20, sample(0.2));  // too late: tick 20 was handed out
  rows.add(0, 40, sample(0.4));
  CHECK(rows.complete_before(40));
  CHECK_FALSE(rows.complete_before(41));
  rows.take(71, &out);
  CHECK(out.size() == 2);
  // At the end everything before the last recorded tick is handed out, whole or not.
  rows.add(1, 990, sample(0.9));
  rows.take_all(990, &out);
  REQUIRE(out.size() == 3);
  CHECK(out[2].k == 40);
  rows.take_all(1000, &out);
  REQUIRE(out.size() == 4);
  CHECK(out[3].k == 990);
  CHECK(rows.complete_before(1000));
}

TEST_CASE("SwarmTracker: in real time a tick whose samples were lost on the way takes the agent's next one back and the run is not lost", "[policy]") {
  const Scenario s = load_scenario(kDir + "square.yaml");
  const TickSchedule ticks(s, 1.0, 100.0);  // ticks every 10 steps
  SwarmTracker tr(s, ticks, false);
  std::vector<SwarmTracker::Sample> out;
  // Agent index 1 (id 2) flies every step, but its truths of steps 495-504 never reach this
  // reader (a lossy link): tick 500's newest before is 494, six steps old, the next is 505.
  for (size_t i : {0u, 2u, 3u}) fly(tr, i, 0, 1000, 0.0);
  fly(tr, 1, 0, 494, 0.0);
  fly(tr, 1, 505, 1000, 0.505);
  const auto o = tr.poll(1.0, &out);
  REQUIRE(o.has_value());
  CHECK(*o == Outcome::completed);
  CHECK(tr.losses().empty());
  const auto smp = std::find_if(out.begin(), out.end(), [](const SwarmTracker::Sample& x) { return x.k == 500; });
  REQUIRE(smp != out.end());
  REQUIRE(smp->present[1]);
  // fly()'s truths stand still (no velocity): the state taken back from step 505 is step 505's.
  CHECK(smp->x[1].p_W.y() == 0.505);
  // A longer gap, past the stale limit either side (steps 595-610 lost): absent, the run lost.
  SwarmTracker gap(s, ticks, false);
  std::vector<SwarmTracker::Sample> out2;
  for (size_t i : {0u, 2u, 3u}) fly(gap, i, 0, 1000, 0.0);
  fly(gap, 1, 0, 594, 0.0);
  fly(gap, 1, 611, 1000, 0.611);
  const auto o2 = gap.poll(1.0, &out2);
  REQUIRE(o2.has_value());
  CHECK(*o2 == Outcome::lost);
  REQUIRE(gap.losses().size() == 1);
  CHECK(gap.losses()[0].k == 600);
  CHECK(gap.losses()[0].k_back == 610);
}

TEST_CASE("A shortened run says what it judged: the phases not reached are neither passed nor failed", "[policy][simulation]") {
  const Scenario s = load_scenario(std::string(BSW_SOURCE_DIR) + "/scenarios/square.yaml");
  SimOptions opt;
  opt.duration_s = 50.0;  // the acquisition (to 40 s) ends within it; the scale-down (to 80 s) does not
  const RunSummary r = simulate(s, opt);
  CHECK(r.phases_reached() == 1);
  CHECK(r.outcome == Outcome::completed);
  const std::string table = summary_table(r);
  INFO(table);
  CHECK(table.find("judged 1 of 5 phases and the end: 4 not reached (the run ended at 50.00 s)") != std::string::npos);
  CHECK(table.find("not reached\n") != std::string::npos);
  // The whole run judges every phase and says nothing of it.
  opt.duration_s.reset();
  CHECK(summary_table(simulate(s, opt)).find("judged") == std::string::npos);
}
