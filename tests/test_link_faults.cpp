// The link's faults (link.hpp): seeded losses, independent or in bursts, and a delay, decided by
// the seed and the step alone; validated in the scenario and on the command line; and what they
// do to the square, in-process (over DDS: tests/py/test_dds.py, TestLossyLockstep).
#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>
#include <sstream>

#include "bsw/agent_runtime.hpp"
#include "bsw/link.hpp"
#include "bsw/rng.hpp"
#include "bsw/simulator.hpp"

using namespace bsw;

namespace {
const std::string kDir = std::string(BSW_SOURCE_DIR) + "/scenarios/";

LinkFaults faults(double drop, double burst = 0.0, int delay = 0) {
  LinkFaults f;
  f.drop = drop;
  f.burst_length = burst;
  f.delay_periods = delay;
  return f;
}

struct LossStats {
  double fraction = 0.0;         // of the steps lost
  double after_loss = 0.0;       // P(lost | the step before was lost)
  double mean_burst = 0.0;       // mean length of a run of losses
};

LossStats stats(LossProcess p, std::int64_t n) {
  std::int64_t lost = 0, pairs = 0, both = 0, bursts = 0;
  bool prev = false;
  for (std::int64_t k = 0; k < n; ++k) {
    const bool l = p.lost(k);
    lost += l;
    if (prev) ++pairs, both += l;
    if (l && !prev) ++bursts;
    prev = l;
  }
  return {static_cast<double>(lost) / static_cast<double>(n), static_cast<double>(both) / static_cast<double>(pairs),
          static_cast<double>(lost) / static_cast<double>(bursts)};
}

/// The square with these link faults, to its end; `duration` 0: the scenario's 210 s.
RunSummary square_with(const LinkFaults& f, double duration = 0.0) {
  Scenario s = load_scenario(kDir + "square.yaml");
  LinkParams link = s.link;
  link.faults = f;
  set_link(s, link, s.link_edges, "test");
  SimOptions opt;
  if (duration > 0.0) opt.duration_s = duration;
  return simulate(s, opt);
}

const PhaseResult& phase(const RunSummary& r, const std::string& name) {
  for (const auto& p : r.phases) {
    if (p.name == name) return p;
  }
  FAIL("no phase " << name);
  return r.phases.front();
}
}  // namespace

TEST_CASE("Independent losses: the rate asked for with no memory and the same from the same seed in any order", "[link][faults]") {
  const LossStats st = stats(LossProcess(faults(0.3), 7), 200000);
  CHECK(st.fraction == Approx(0.3).margin(0.005));    // 5 sigma
  CHECK(st.after_loss == Approx(0.3).margin(0.01));   // independent of the step before
  // A pure function of (seed, step): queried backwards, a second process loses the same steps.
  LossProcess a(faults(0.3), 7), b(faults(0.3), 7), other(faults(0.3), 8);
  std::vector<bool> forward(5000);
  for (std::int64_t k = 0; k < 5000; ++k) forward[static_cast<size_t>(k)] = a.lost(k);
  int same = 0, agree_other = 0;
  for (std::int64_t k = 4999; k >= 0; --k) same += b.lost(k) == forward[static_cast<size_t>(k)];
  for (std::int64_t k = 0; k < 5000; ++k) agree_other += other.lost(k) == forward[static_cast<size_t>(k)];
  CHECK(same == 5000);
  // Another seed: two independent draws agree with probability 0.3^2 + 0.7^2 = 0.58.
  CHECK(agree_other / 5000.0 == Approx(0.58).margin(0.03));
  CHECK_FALSE(LossProcess(faults(0.0), 7).lost(3));
}

TEST_CASE("Bursts: the long-run rate asked for in runs of the mean length asked for and decided by the step", "[link][faults]") {
  const LossStats st = stats(LossProcess(faults(0.3, 5.0), 11), 400000);
  CHECK(st.fraction == Approx(0.3).margin(0.02));
  CHECK(st.mean_burst == Approx(5.0).margin(0.25));
  CHECK(st.after_loss == Approx(0.8).margin(0.02));  // 1 - 1/burst_length: losses cluster
  // The chain runs over steps, not over calls: asking for every third step, or jumping ahead and
  // then back (within 64 steps), gives the same answers as asking for every step.
  LossProcess every(faults(0.3, 5.0), 11), sparse(faults(0.3, 5.0), 11), jumping(faults(0.3, 5.0), 11);
  std::vector<bool> all(3000);
  for (std::int64_t k = 0; k < 3000; ++k) all[static_cast<size_t>(k)] = every.lost(k);
  int mismatches = 0;
  for (std::int64_t k = 0; k < 3000; k += 3) mismatches += sparse.lost(k) != all[static_cast<size_t>(k)];
  for (std::int64_t k = 40; k < 3000; k += 40) {
    mismatches += jumping.lost(k) != all[static_cast<size_t>(k)];
    mismatches += jumping.lost(k - 30) != all[static_cast<size_t>(k - 30)];
  }
  CHECK(mismatches == 0);
  // Far behind the newest step asked for: lost (too old to matter).
  CHECK(jumping.lost(2999 - 100));
}

TEST_CASE("Delay: a sample is usable from delay_periods after it was sent until max_age_periods", "[link][faults]") {
  LinkParams p;
  p.max_age_periods = 5;
  p.faults = faults(0.0, 0.0, 2);
  Link l(p, 1);
  RigidBodyState x;
  const NeighborBroadcast m;
  for (std::int64_t k = 0; k <= 10; ++k) {
    x.p_W.x() = static_cast<double>(k);
    l.deliver_truth(k, x), l.deliver_broadcast(k, m);
    const auto u = l.use(k);
    if (k < 2) {
      CHECK_FALSE(u.has_value());  // nothing is 2 periods old yet
    } else {
      REQUIRE(u.has_value());
      CHECK(u->truth.step == k - 2);
      CHECK(u->truth.value->p_W.x() == static_cast<double>(k - 2));
    }
  }
  // The sender stops: its step-10 data is used up to step 15, then it is missing.
  CHECK(l.use(15)->truth.step == 10);
  CHECK_FALSE(l.use(16).has_value());
}

TEST_CASE("A lossy link loses a sample of either stream on its own and the data used is the newest kept", "[link][faults]") {
  LinkParams p;
  p.faults = faults(0.5);
  Link l(p, 99);
  LossProcess truth_loss(p.faults, SplitMix64(99, 1).next()), msg_loss(p.faults, SplitMix64(99, 2).next());
  RigidBodyState x;
  const NeighborBroadcast m;
  int used = 0, either_lost = 0;
  for (std::int64_t k = 0; k < 2000; ++k) {
    l.deliver_truth(k, x), l.deliver_broadcast(k, m);
    const bool t_lost = truth_loss.lost(k), m_lost = msg_loss.lost(k);
    either_lost += t_lost || m_lost;
    const auto u = l.use(k);
    if (!t_lost && !m_lost) {
      REQUIRE(u.has_value());
      CHECK(u->truth.step == k);
      CHECK(u->msg.step == k);
      ++used;
    } else if (u) {
      CHECK((u->truth.step < k || u->msg.step < k));  // an older sample stands in
    }
  }
  CHECK(either_lost / 2000.0 == Approx(0.75).margin(0.04));  // 1 - 0.5^2: the streams draw apart
  CHECK(used / 2000.0 == Approx(0.25).margin(0.04));
}

TEST_CASE("Link faults are validated in the scenario and on the command line and move the analysis", "[link][faults][scenario]") {
  LinkParams p;
  CHECK_FALSE(link_problem(p).has_value());
  p.faults.drop = 1.0;
  CHECK(link_problem(p)->field == "link.drop");
  p.faults.drop = -0.1;
  CHECK(link_problem(p)->field == "link.drop");
  p.faults = faults(0.3, 0.5);
  CHECK(link_problem(p)->field == "link.burst_length");
  p.faults = faults(0.9, 5.0);  // a 90 % loss needs bursts of at least 9
  CHECK(link_problem(p)->field == "link.burst_length");
  p.faults = faults(0.9, 10.0);
  CHECK_FALSE(link_problem(p).has_value());
  p.faults = faults(0.0, 0.0, 6);  // beyond max_age_periods = 5
  REQUIRE(link_problem(p).has_value());
  CHECK(link_problem(p)->reason.find("too old") != std::string::npos);

  Scenario s = load_scenario(kDir + "square.yaml");
  const Scenario before = s;
  LinkParams bad = s.link;
  bad.faults.delay_periods = 9;
  try {
    set_link(s, bad, s.link_edges, "command line");
    FAIL("a delay beyond max_age_periods was accepted");
  } catch (const ScenarioError& e) {
    CHECK(std::string(e.what()).rfind("command line: link.delay_periods: exceeds link.max_age_periods (5)", 0) == 0);
  }
  CHECK(s.link.faults.delay_periods == 0);  // unchanged
  // The feed-forward lag of law (22) grows with the delay: (1 + d) times.
  LinkParams delayed = s.link;
  delayed.faults.delay_periods = 3;
  set_link(s, delayed, s.link_edges, "test");
  CHECK(s.checks.ff_lag_s == Approx(4.0 * before.checks.ff_lag_s).epsilon(1e-12));
  CHECK(s.checks.ff_lag_limit_s == before.checks.ff_lag_limit_s);
  // Links seed by direction: i's link from j is not j's link from i.
  CHECK(link_seed(1, 1, 2) != link_seed(1, 2, 1));
  CHECK(link_seed(1, 1, 2) != link_seed(2, 1, 2));
}

TEST_CASE("The square under link faults: every phase passes and converges more slowly within the bound stated", "[link][faults][simulation]") {
  // docs/faults.md, "Faults on the links". The bound: with up to 30 % of the samples lost (independently,
  // or in bursts of up to 20 samples on average) or a delay of up to max_age_periods (5), every
  // phase passes; the rotation phase's end error (the turn's lag) stays within 1.35 times the
  // perfect link's; bursts leave the scale-up phase's end error above 1e-5 and below 5e-4.
  const RunSummary perfect = square_with(faults(0.0));
  REQUIRE(perfect.pass());
  const double rotation = phase(perfect, "rotation").max_bearing_error_end;
  CHECK(phase(perfect, "scale_up").max_bearing_error_end < 1e-6);
  struct Case {
    LinkFaults f;
    bool bursts;
  };
  for (const Case& c : {Case{faults(0.3), false}, Case{faults(0.3, 4.0), true}, Case{faults(0.3, 20.0), true},
                        Case{faults(0.0, 0.0, 1), false}, Case{faults(0.0, 0.0, 5), false},
                        Case{faults(0.3, 4.0, 1), true}}) {
    CAPTURE(c.f.drop, c.f.burst_length, c.f.delay_periods);
    const RunSummary r = square_with(c.f);
    CHECK(r.outcome == Outcome::completed);
    CHECK(r.pass());
    CHECK(phase(r, "rotation").max_bearing_error_end <= 1.35 * rotation);
    CHECK(phase(r, "rotation").max_bearing_error_end > rotation);  // the faults do cost something
    const double scale_up = phase(r, "scale_up").max_bearing_error_end;
    if (c.bursts) {
      CHECK(scale_up > 1e-5);
      CHECK(scale_up < 5e-4);
    }
  }
  // Past the bound: half the samples lost in bursts of 10 fails the scale-up phase.
  const RunSummary heavy = square_with(faults(0.5, 10.0));
  CHECK_FALSE(phase(heavy, "scale_up").pass());
}

TEST_CASE("The analysis warns of a link delay before it breaks a formation and refuses at the break", "[link][faults][analysis]") {
  // A stiff square (k_p = 20, k_v = 0.4: k_v/k_p = 20 ms) whose link delay grows a period at a
  // time: the feed-forward lag (1 + d) h / nu_min = 4 ms (1 + d). Each delay flown 60 s, analysis
  // bypassed; "lost": the final bearing error above 0.1.
  std::ifstream in(kDir + "square.yaml");
  std::stringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  const auto at = text.find("formation: {kp: 0.5, kv: 2.0}");
  REQUIRE(at != std::string::npos);
  text.replace(at, 29, "formation: {kp: 20.0, kv: 0.4}");
  int first_warned = -1, first_refused = -1, first_lost = -1;
  for (int d = 0; d <= 8; ++d) {
    Scenario s = read_scenario(text, "stiff.yaml");
    s.link.max_age_periods = 10;
    s.link.faults.delay_periods = d;
    Analysis a = analyse(s);
    const bool warned = !a.warnings.empty() && a.warnings.back().find("feed-forward") != std::string::npos;
    if (warned && first_warned < 0) first_warned = d;
    if (!a.ok() && first_refused < 0) first_refused = d;
    s.checks = a.checks;
    s.shape_W0 = a.shape_F;
    SimOptions opt;
    opt.duration_s = 60.0;
    const double final_error = simulate(s, opt).final.max_bearing_error_end;
    CAPTURE(d, a.checks.ff_lag_s, final_error);
    if (!(final_error < 0.1) && first_lost < 0) first_lost = d;
    if (d <= 1) CHECK(final_error < 1e-4);  // converged
  }
  CHECK(first_warned == 2);   // lag 12 ms >= half of 20 ms
  CHECK(first_refused == 5);  // lag 24 ms >= 20 ms
  CHECK(first_lost == 5);     // measured: 0.18 at 60 s (0.04 at d = 4)
  CHECK(first_warned < first_lost);
  CHECK(first_refused <= first_lost);
}

TEST_CASE("In-process snapshots: a perfect link keeps the pointers and a faulty one copies and loses", "[link][faults]") {
  std::vector<RigidBodyState> x(1);
  std::vector<NeighborBroadcast> m(1);
  Link perfect;
  perfect.deliver_snapshot(4, x[0], m[0]);
  auto u = perfect.use(4);
  REQUIRE(u.has_value());
  CHECK(u->truth.value == &x[0]);  // no copy
  CHECK(u->msg.value == &m[0]);
  CHECK(perfect.use(9)->truth.step == 4);  // the stale rule holds for snapshots too
  CHECK_FALSE(perfect.use(10).has_value());
  CHECK_FALSE(perfect.use(3).has_value());
  // Fed the other way afterwards, the link forgets the snapshot.
  x[0].p_W.x() = 5.0;
  perfect.deliver_truth(5, x[0]);
  perfect.deliver_broadcast(5, m[0]);
  u = perfect.use(5);
  REQUIRE(u.has_value());
  CHECK(u->truth.value != &x[0]);
  CHECK(u->truth.value->p_W.x() == 5.0);

  LinkParams p;
  p.faults = faults(0.5);
  Link faulty(p, 3), copied(p, 3);
  int kept = 0;
  for (std::int64_t k = 0; k < 400; ++k) {
    x[0].p_W.x() = static_cast<double>(k);
    faulty.deliver_snapshot(k, x[0], m[0]);
    copied.deliver_truth(k, x[0]), copied.deliver_broadcast(k, m[0]);
    const auto a = faulty.use(k), b = copied.use(k);
    REQUIRE(a.has_value() == b.has_value());  // the same losses either way
    if (!a) continue;
    CHECK(a->truth.value != &x[0]);
    CHECK(a->truth.step == b->truth.step);
    CHECK(a->truth.value->p_W.x() == static_cast<double>(a->truth.step));  // its own copy, of its step
    kept += a->truth.step == k;
  }
  CHECK(kept / 400.0 == Approx(0.5).margin(0.08));  // the truth of step k itself survives half the time
}

TEST_CASE("A follower that hears nobody coasts for kCoastLimit_s then brakes to hover", "[link][hold]") {
  // GIVEN follower 3 of the square flying at 1 m/s along x, whose links deliver nothing at all
  const Scenario s = load_scenario(std::string(BSW_SOURCE_DIR) + "/scenarios/square.yaml");
  const int index = s.index_of(3);
  RigidBodyState x0 = initial_states(s)[static_cast<size_t>(index)];
  x0.v_W = Vec3(1.0, 0.0, 0.0);
  AgentRuntime rt(s, index, x0);
  const double hz = s.rates.control_hz;
  const auto coast = static_cast<std::int64_t>(std::llround(kCoastLimit_s * hz));
  std::int64_t k = 0;
  // WHEN it steps: THEN it holds, first coasting: no translational command, the velocity kept
  for (; k < coast; ++k) {
    rt.step(k, nullptr);
    REQUIRE(rt.last_output().status == StepStatus::hold);
    REQUIRE(rt.last_output().accel_torque().accel_F == Vec3::Zero());
  }
  CHECK((rt.truth().v_W - x0.v_W).norm() < 1e-12);
  // THEN it brakes: u = -k_v v, so the speed decays as exp(-k_v t) (forward Euler per period)
  const double kv = s.formation.kv;
  for (; k < coast + std::llround(1.0 * hz); ++k) rt.step(k, nullptr);
  CHECK(rt.last_output().status == StepStatus::hold);
  const double expected = std::pow(1.0 - kv / hz, static_cast<double>(k - coast));
  CHECK(rt.truth().v_W.norm() == Approx(expected).epsilon(0.02));
  CHECK(rt.truth().v_W.norm() < 0.2);  // exp(-2) = 0.135
  CHECK(std::abs(rt.truth().v_W.z()) < 1e-12);  // at its altitude
}

namespace {
std::string file_text(const std::string& name) {
  std::ifstream in(kDir + name);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// The square with a `link:` section of this text.
Scenario square_with_link(const std::string& link_yaml) { return parse_scenario(file_text("square.yaml") + link_yaml, "edges.yaml"); }

std::string refusal(const std::string& scenario, const std::string& link_yaml) {
  try {
    parse_scenario(file_text(scenario) + link_yaml, "edges.yaml");
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "accepted";
}
}  // namespace

TEST_CASE("link.edges: a link's own faults by direction in every agent's runtime and refused when wrong", "[link][faults]") {
  const std::string edges =
      "link:\n  drop: 0.1\n  edges:\n"
      "    - {between: [1, 3], drop: 0.6, burst_length: 8}\n"
      "    - {from: 2, to: 4, delay_periods: 2}\n";
  const Scenario s = square_with_link(edges);
  REQUIRE(s.link_edges.size() == 3);
  // between: both directions, the fields it gives; the others are the link's.
  for (const auto& [to, from] : {std::pair{3, 1}, std::pair{1, 3}}) {
    const LinkFaults f = link_params(s, to, from).faults;
    CHECK(f.drop == 0.6);
    CHECK(f.burst_length == 8.0);
    CHECK(f.delay_periods == 0);
  }
  // from/to: that direction only.
  CHECK(link_params(s, 4, 2).faults.delay_periods == 2);
  CHECK(link_params(s, 4, 2).faults.drop == 0.1);
  CHECK(link_params(s, 2, 4).faults.delay_periods == 0);
  CHECK(link_params(s, 2, 1).faults.drop == 0.1);
  CHECK(link_params(s, 2, 1).faults.burst_length == 0.0);
  CHECK(max_link_delay_periods(s) == 2);
  // The feed-forward check takes the worst link: the lag of a delay of 2 periods, (1 + 2) times.
  const Scenario plain = load_scenario(kDir + "square.yaml");
  CHECK(s.checks.ff_lag_s == Approx(3.0 * plain.checks.ff_lag_s).epsilon(1e-12));

  // Every agent's runtime has them, link by link (AgentRuntime, the same in both executions).
  const auto initial = initial_states(s);
  for (int i = 0; i < static_cast<int>(s.agents.size()); ++i) {
    AgentRuntime rt(s, i, initial[static_cast<size_t>(i)]);
    for (size_t n = 0; n < rt.neighbors().size(); ++n) {
      const int from = s.agents[static_cast<size_t>(rt.neighbors()[n])].id, to = s.agents[static_cast<size_t>(i)].id;
      CAPTURE(from, to);
      const LinkFaults want = link_params(s, to, from).faults, got = rt.link(n).params().faults;
      CHECK(got.drop == want.drop);
      CHECK(got.burst_length == want.burst_length);
      CHECK(got.delay_periods == want.delay_periods);
    }
  }

  // The run flies them: it passes, and differs from the run with the default on every link.
  SimOptions opt;
  opt.duration_s = 30.0;
  const RunSummary own = simulate(s, opt);
  const RunSummary uniform = simulate(square_with_link("link:\n  drop: 0.1\n"), opt);
  CHECK(own.outcome == Outcome::completed);
  CHECK(own.final.max_bearing_error_end < 1e-2);
  CHECK(own.final.max_bearing_error_end != uniform.final.max_bearing_error_end);

  // The command line sets a fault on every link, the ones with faults of their own too; a value
  // refused names the link.
  Scenario changed = s;
  LinkParams all = changed.link;
  all.faults.drop = 0.2;
  std::vector<EdgeLinkFaults> own_links = changed.link_edges;
  for (EdgeLinkFaults& e : own_links) e.faults.drop = 0.2;
  set_link(changed, all, own_links, "command line");
  CHECK(link_params(changed, 3, 1).faults.drop == 0.2);
  CHECK(link_params(changed, 3, 1).faults.burst_length == 8.0);
  CHECK(link_params(changed, 4, 2).faults.delay_periods == 2);
  own_links.front().faults.drop = 1.5;
  try {
    set_link(changed, all, own_links, "command line");
    FAIL("a drop of 1.5 was accepted");
  } catch (const ScenarioError& e) {
    CHECK(std::string(e.what()) == "command line: link.drop of the link from agent 1 to agent 3: must be in [0, 1)");
  }
  CHECK(link_params(changed, 3, 1).faults.drop == 0.2);  // unchanged

  // Refused, with the entry and the reason.
  const auto refused = [](const std::string& scenario, const std::string& entry) {
    return refusal(scenario, "link:\n  edges:\n    - " + entry + "\n");
  };
  CHECK(refused("cube.yaml", "{between: [1, 8], drop: 0.3}") ==
        "edges.yaml: link.edges[0]: agents 1 and 8 are not neighbours (adjacency): there is no link between them");
  CHECK(refused("square.yaml", "{between: [1, 9], drop: 0.3}") == "edges.yaml: link.edges[0].between[1]: unknown agent id 9");
  CHECK(refused("square.yaml", "{from: 1, to: 1, drop: 0.3}") == "edges.yaml: link.edges[0]: agent 1 has no link to itself");
  CHECK(refused("square.yaml", "{from: 1, drop: 0.3}") ==
        "edges.yaml: link.edges[0]: give between: [id_i, id_j] (both directions) or from and to (one)");
  CHECK(refused("square.yaml", "{between: [1, 2], from: 1, to: 2, drop: 0.3}") ==
        "edges.yaml: link.edges[0]: give either between or from and to, not both");
  CHECK(refused("square.yaml", "{between: [1, 2]}") ==
        "edges.yaml: link.edges[0]: gives no fault (drop, burst_length or delay_periods)");
  CHECK(refused("square.yaml", "{between: [1, 2], drop: 1.2}") == "edges.yaml: link.edges[0].drop: must be in [0, 1)");
  CHECK(refused("square.yaml", "{between: [1, 2], delay_periods: 6}").rfind("edges.yaml: link.edges[0].delay_periods: exceeds", 0) == 0);
  CHECK(refused("square.yaml", "{between: [1, 2], loss: 0.3}").rfind("edges.yaml: link.edges[0].loss: unknown key", 0) == 0);
  CHECK(refusal("square.yaml", "link:\n  edges:\n    - {between: [1, 3], drop: 0.3}\n    - {from: 3, to: 1, drop: 0.5}\n") ==
        "edges.yaml: link.edges[1]: the link from agent 3 to agent 1 is given faults twice");
}
