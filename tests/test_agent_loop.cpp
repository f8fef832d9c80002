// The agent's loop (agent_loop.hpp): the leader reference's stale rule, LAND and the loop's end,
// lateness, rejoining; and the same decisions flown in process (a silent leader process, a LAND),
// where the byte-equality test of the DDS lockstep reaches them too.
#include <catch2/catch.hpp>

#include <cmath>

#include "bsw/agent_loop.hpp"
#include "bsw/liveness.hpp"
#include "bsw/run_policy.hpp"
#include "bsw/sample_check.hpp"
#include "bsw/simulator.hpp"
#include "scenario_edit.hpp"

using namespace bsw;

namespace {

LeaderReference moving(double x, double v) {
  LeaderReference r;
  r.p_W = Vec3(x, 0.0, -1.0);
  r.v_W = Vec3(v, 0.0, 0.0);
  return r;
}

Scenario square_with(const std::string& from, const std::string& to) {
  std::string text = test::shipped_scenario("square.yaml");
  const size_t at = text.find(from);
  REQUIRE(at != std::string::npos);
  text.replace(at, from.size(), to);
  return parse_scenario(text, "edited.yaml");
}

}  // namespace

TEST_CASE("ReferenceLink: fresh within the stale limit and then decelerated from where it went stale", "[agent_loop]") {
  // GIVEN a link with a stale limit of 5 periods at 100 Hz, and a reference at step 10
  ReferenceLink link(5, 100.0);
  CHECK_FALSE(link.use(0).has_value());
  const LeaderReference r = moving(2.0, 0.5);
  link.deliver(10, r);
  // THEN steps 10-15 fly it as it is, and say it is fresh
  for (std::int64_t k = 10; k <= 15; ++k) {
    const auto u = link.use(k);
    REQUIRE(u);
    CHECK_FALSE(u->stale);
    CHECK(u->age == k - 10);
    CHECK(u->ref->p_W == r.p_W);
  }
  // AND from step 16 it is decelerated from the moment it went stale: 0.01 s later at step 16
  const auto u16 = link.use(16);
  REQUIRE(u16);
  CHECK(u16->stale);
  const LeaderReference d = decelerated(r, 0.01);
  CHECK(u16->ref->p_W == d.p_W);
  CHECK(u16->ref->v_W.x() < 0.5);
  // AND far on, it has come to rest 2 v0 tau beyond the reference (reference.hpp)
  const auto far = link.use(10 + 5 + 100 * 20);
  REQUIRE(far);
  CHECK(far->ref->v_W.norm() < 1e-6);
  CHECK(far->ref->p_W.x() == Approx(2.0 + 2.0 * 0.5 * kReferenceDecay_s).margin(1e-6));
  // AND an older reference than the newest is ignored, a newer one is fresh again
  link.deliver(9, moving(100.0, 0.0));
  CHECK(link.newest() == 10);
  link.deliver(40, moving(3.0, 0.5));
  CHECK_FALSE(link.use(40)->stale);
  CHECK(link.use(40)->ref->p_W.x() == 3.0);
}

TEST_CASE("ReferenceLink: an outage loses every reference sent in its window and no other", "[agent_loop]") {
  ReferenceLink link(5, 1000.0, {Outage{1.0, 0.5}});
  for (std::int64_t k = 0; k < 2000; ++k) link.deliver(k, moving(static_cast<double>(k), 0.0));
  // The last reference before the window (step 999) was the newest until step 1500 came.
  CHECK(link.newest() == 1999);
  ReferenceLink probe(5, 1000.0, {Outage{1.0, 0.5}});
  for (std::int64_t k = 0; k < 1500; ++k) probe.deliver(k, moving(static_cast<double>(k), 0.0));
  CHECK(probe.newest() == 999);
  probe.deliver(1500, moving(1500.0, 0.0));
  CHECK(probe.newest() == 1500);
}

TEST_CASE("AgentLoop: a LAND stops the loop land_settle_s after it took effect and not before it is due", "[agent_loop]") {
  const Scenario s = load_scenario(std::string(BSW_SOURCE_DIR) + "/scenarios/square.yaml");
  const std::int64_t k_end = end_step(s.duration_s, s.rates.control_hz);
  AgentLoop loop(s, 2, initial_states(s)[2], k_end, 2.0);
  CHECK(loop.stop_step() == k_end);
  loop.command(OperatorCommand::hold, 5);    // agents act on LAND only
  loop.command(OperatorCommand::land, 10);
  loop.command(OperatorCommand::land, 3);    // only the first LAND counts
  std::int64_t steps = 0;
  while (!loop.done()) {
    // Before step 10 the LAND is not in force: the run's end is still the stop.
    if (loop.k() < 10) CHECK(loop.stop_step() == k_end);
    loop.step();
    ++steps;
  }
  CHECK(loop.landed());
  CHECK(steps == 10 + 2000);
  CHECK(loop.k() == loop.stop_step());
  CHECK(loop.final_health() == LoopHealth::landed);
  // A LAND effective "now" (negative) takes the step at hand.
  AgentLoop now(s, 2, initial_states(s)[2], k_end, 0.5);
  for (int i = 0; i < 7; ++i) now.step();
  now.command(OperatorCommand::land, -1);
  CHECK(now.done() == false);
  CHECK(now.stop_step() == 7 + 500);
  // Without a LAND the loop ends at the run's end, stopped.
  AgentLoop short_run(s, 2, initial_states(s)[2], 3);
  while (!short_run.done()) short_run.step();
  CHECK(short_run.k() == 3);
  CHECK(short_run.final_health() == LoopHealth::stopped);
}

TEST_CASE("AgentLoop: lateness is a missed deadline past one period and a skip to the grid past the liveness timeout", "[agent_loop]") {
  const Scenario s = load_scenario(std::string(BSW_SOURCE_DIR) + "/scenarios/square.yaml");
  AgentLoop loop(s, 2, initial_states(s)[2], 100000);
  const double period = 1.0 / s.rates.control_hz;
  CHECK(loop.on_late_start(0.5 * period) == 0);
  CHECK(loop.counters().missed == 0);
  CHECK(loop.on_late_start(1.5 * period) == 0);
  CHECK(loop.counters().missed == 1);
  loop.step();
  const Vec3 p = loop.runtime().truth().p_W;
  // 2.5 s without running: 2500 steps skipped, each a missed deadline, and a take-off at rest.
  CHECK(loop.on_late_start(kLivenessTimeout_s + 0.5 + 0.1 * period) == 2500);
  CHECK(loop.k() == 2501);
  CHECK(loop.counters().missed == 2501);
  CHECK(loop.counters().left_behind == 1);
  CHECK(loop.runtime().truth().p_W == p);
  CHECK(loop.runtime().truth().v_W.norm() == 0.0);
}

TEST_CASE("Rejoining: left behind beyond kRejoinBehind and rejoining ahead within the step window and the run", "[agent_loop]") {
  CHECK_FALSE(left_behind(1000, 1000 + kRejoinBehind));
  CHECK(left_behind(1000, 1001 + kRejoinBehind));
  const double hz = 1000.0;
  const std::int64_t ahead = std::min(kRejoinAhead, step_window_half_width(hz) * 3 / 4);
  CHECK(ahead > 0);
  CHECK(rejoin_step(5000, 100000, hz) == 5000 + ahead);
  CHECK(rejoin_step(5000, 5010, hz) == 5010);
  CHECK(ahead < step_window_half_width(hz));  // inside the neighbours' window
}

TEST_CASE("In process: a silent leader process (link.reference_outages) decelerates the leaders to hover and then they fly on", "[agent_loop][simulation]") {
  // GIVEN the square whose leaders hear no reference sent in [60 s, 65 s), and the square itself
  const std::string outage = "link: {reference_outages: [{at: 60.0, for: 5.0}]}\nschedule:";
  const Scenario s = square_with("schedule:", outage);
  const Scenario plain = load_scenario(std::string(BSW_SOURCE_DIR) + "/scenarios/square.yaml");
  REQUIRE(s.reference_outages.size() == 1);
  Simulation sim(s), ref(plain);
  const size_t leader = 0;
  REQUIRE(s.agents[leader].role == Role::leader);
  // WHEN both fly to just before the outage THEN they are equal, bit for bit
  while (sim.tick() < 60000) sim.step(), ref.step();
  for (size_t i = 0; i < s.agents.size(); ++i) CHECK(sim.states()[i].p_W == ref.states()[i].p_W);
  // WHEN the outage goes on: within the stale limit (5 periods) the leaders fly the last reference
  while (sim.tick() < 60005) sim.step(), ref.step();
  CHECK(sim.loop(leader).health() != LoopHealth::hold);
  CHECK(sim.loop(leader).counters().reference_stale == 0);
  // THEN past it they hold, on the last reference decelerated, and come to rest: 4.995 s later
  // the decelerated reference is at rest (e^-10 of its speed), the leader within a few mm/s of it
  while (sim.tick() < 65000) sim.step(), ref.step();
  CHECK(sim.loop(leader).health() == LoopHealth::hold);
  const std::int64_t stale = sim.loop(leader).counters().reference_stale;
  CHECK(stale == 65000 - 60005);
  for (size_t i = 0; i < s.agents.size(); ++i) {
    if (s.agents[i].role == Role::leader) CHECK(sim.loop(i).counters().reference_stale == stale);
    if (s.agents[i].role == Role::follower) CHECK(sim.loop(i).counters().reference_stale == 0);
  }
  CHECK(sim.states()[leader].v_W.norm() < 0.01);
  CHECK(ref.states()[leader].v_W.norm() == Approx(0.5).margin(0.01));  // the schedule flew on at 0.5 m/s
  // AND the formation kept its shape meanwhile: every leader decelerates the same way
  double worst = 0.0;
  for (const EdgeError& e : sim.errors()) worst = std::max(worst, e.bearing);
  CHECK(worst < 1e-3);
  // WHEN references come again, the leaders fly on; THEN they are fresh, and the run ends
  // passing every phase after the scale-down's (the outage falls in it, 40-80 s)
  sim.step();
  CHECK(sim.loop(leader).health() != LoopHealth::hold);
  const RunSummary r = simulate(s, {});
  REQUIRE(r.phases.size() == 5);
  for (size_t p = 1; p < r.phases.size(); ++p) {
    INFO(r.phases[p].name << ": " << r.phases[p].max_bearing_error_end);
    CHECK(r.phases[p].pass());
  }
}

TEST_CASE("In process: a LAND stops every loop kLandSettle_s after it took effect with the outcome landed", "[agent_loop][simulation]") {
  const Scenario s = load_scenario(std::string(BSW_SOURCE_DIR) + "/scenarios/square.yaml");
  SimOptions opt;
  opt.commands.push_back(parse_timed_command("land@30", s.rates.control_hz));
  const RunSummary r = simulate(s, opt);
  CHECK(r.outcome == Outcome::landed);
  CHECK(r.final.k_end == 30000 + std::llround(kLandSettle_s * s.rates.control_hz));
  Simulation sim(s, opt.commands);
  while (!sim.done()) sim.step();
  CHECK(sim.tick() == r.final.k_end);
  CHECK(sim.landed());
  for (size_t i = 0; i < s.agents.size(); ++i) CHECK(sim.loop(i).final_health() == LoopHealth::landed);
}
