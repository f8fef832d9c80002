// Property tests of the leaders' reference (common/src/reference.cpp) on random schedules: the
// closed-form derivatives against central finite differences, the shape it describes, and the
// continuity promised at the start and end of every manoeuvre. In the style of manif's and
// Sophus' tests: many seeded random cases, tolerances derived from the step.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <vector>

#include "bsw/reference.hpp"
#include "bsw/rng.hpp"
#include "bsw/scenario.hpp"
#include "bsw/simulator.hpp"
#include "scenario_edit.hpp"

using namespace bsw;

namespace {

Vec3 random_vec(SplitMix64& r) { return {r.normal(), r.normal(), r.normal()}; }

/// A random schedule within the ranges the tolerances below assume: |base velocity| ~ 0.5 m/s,
/// scales in [0.5, 2], altitude steps up to 5 m, heading steps up to 2 rad, every manoeuvre at
/// least 3 s long and finished before the next phase (as the scenario loader requires), and
/// phases that often carry two or three manoeuvres at once (so the cross terms are exercised).
Schedule random_schedule(SplitMix64& r) {
  Schedule s;
  s.base_velocity_W = 0.5 * random_vec(r);
  s.origin_W = 3.0 * random_vec(r);
  s.initial_scale = r.uniform(0.5, 2.0);
  s.initial_heading = r.uniform(-3.0, 3.0);
  const int n = 3 + static_cast<int>(r.uniform(0.0, 4.0));
  double t = 0.0;
  for (int k = 0; k < n; ++k) {
    Phase ph;
    ph.name = "phase" + std::to_string(k);
    ph.t_start = t;
    const double gap = r.uniform(5.0, 40.0);
    ph.t_end = t + gap;
    const auto duration = [&] { return r.uniform(3.0, std::min(20.0, gap)); };
    if (r.uniform01() < 0.6) {
      const double to = r.uniform(0.5, 2.0);
      ph.scale = Maneuver{to, duration()};
    }
    if (r.uniform01() < 0.6) {
      const double dz = r.uniform(-5.0, 5.0);
      ph.altitude = Maneuver{dz, duration()};
    }
    if (r.uniform01() < 0.6) {
      const double dpsi = r.uniform(-2.0, 2.0);
      ph.heading = Maneuver{dpsi, duration()};
    }
    s.phases.push_back(ph);
    t += gap;
  }
  return s;
}

/// Every instant where a manoeuvre starts or ends: there the third derivative of the quintic
/// smoothstep jumps, so a central difference of a second derivative straddling it is only O(h).
std::vector<double> boundaries(const Schedule& s) {
  std::vector<double> b;
  for (const Phase& ph : s.phases) {
    for (const auto& m : {ph.scale, ph.altitude, ph.heading}) {
      if (m) {
        b.push_back(ph.t_start);
        b.push_back(ph.t_start + m->duration);
      }
    }
  }
  return b;
}

double end_of(const Schedule& s) { return s.phases.back().t_end; }

}  // namespace

TEST_CASE("leader_reference: v a omega_d and omega_d_dot are the derivatives of p v Q_d and omega_d (finite differences)", "[reference]") {
  // Central differences with h = 1e-4 s. Truncation error h^2/6 sup|f'''|: with the ranges of
  // random_schedule, |p'''| < ~100 m/s^3 and |v'''| < ~500 m/s^4 (the smoothstep's third and
  // fourth derivatives are at most 60 and 360 over duration^3, duration^4, times the steps, and
  // the heading terms add up to psi_dot^3 |r| s), i.e. < 2e-7 and < 1e-6; rounding eps |f| / h
  // < 1e-9 for |p| < 300 m. The quaternion and the heading rate are smoother (|psi'''| < 5).
  // Tolerances: 1e-6 for v and the quaternion rate, 3e-6 for a and omega_d_dot.
  SplitMix64 r(61);
  const double h = 1e-4;
  double worst_v = 0.0, worst_a = 0.0, worst_q = 0.0, worst_w = 0.0, worst_f = 0.0;
  int samples = 0, turning_and_scaling = 0, skipped = 0;
  for (int sched = 0; sched < 200; ++sched) {
    const Schedule s = random_schedule(r);
    const std::vector<double> b = boundaries(s);
    for (int k = 0; k < 50; ++k) {
      const double t = r.uniform(0.0, end_of(s));
      const Vec3 r_F = random_vec(r);
      if (std::any_of(b.begin(), b.end(), [&](double tb) { return std::abs(t - tb) < 2.0 * h; })) {
        ++skipped;
        continue;
      }
      const double tp = t + h, tm = t - h, dt = tp - tm;  // the step actually taken
      const FormationState f = evaluate(s, t), fp = evaluate(s, tp), fm = evaluate(s, tm);
      const LeaderReference x = leader_reference(f, r_F), xp = leader_reference(fp, r_F),
                            xm = leader_reference(fm, r_F);
      const Vec3 fd_v = (xp.p_W - xm.p_W) / dt;
      const Vec3 fd_a = (xp.v_W - xm.v_W) / dt;
      const Eigen::Vector4d fd_q = (xp.q_WD.coeffs() - xm.q_WD.coeffs()) / dt;
      const Vec3 fd_w = (xp.omega_D - xm.omega_D) / dt;
      worst_v = std::max(worst_v, (fd_v - x.v_W).norm());
      worst_a = std::max(worst_a, (fd_a - x.a_W).norm());
      worst_q = std::max(worst_q, (fd_q - quat_derivative_coeffs(x.q_WD, x.omega_D)).norm());
      worst_w = std::max(worst_w, (fd_w - x.domega_D).norm());
      // The formation state's own derivatives, the ingredients of the above.
      worst_f = std::max({worst_f, std::abs((fp.scale - fm.scale) / dt - f.scale_dot),
                          std::abs((fp.scale_dot - fm.scale_dot) / dt - f.scale_ddot),
                          std::abs((fp.heading - fm.heading) / dt - f.heading_dot),
                          std::abs((fp.heading_dot - fm.heading_dot) / dt - f.heading_ddot),
                          ((fp.origin - fm.origin) / dt - f.origin_dot).norm(),
                          ((fp.origin_dot - fm.origin_dot) / dt - f.origin_ddot).norm()});
      ++samples;
      if (std::abs(f.heading_dot) > 0.01 && std::abs(f.scale_dot) > 0.01) ++turning_and_scaling;
    }
  }
  INFO("worst |fd - closed form|: v " << worst_v << ", a " << worst_a << ", Q_d rate " << worst_q
       << ", omega_d_dot " << worst_w << ", formation state " << worst_f << "; " << samples << " samples, "
       << turning_and_scaling << " while turning and scaling, " << skipped << " skipped near a boundary");
  CHECK(worst_v < 1e-6);
  CHECK(worst_a < 3e-6);
  CHECK(worst_q < 1e-6);
  CHECK(worst_w < 3e-6);
  CHECK(worst_f < 3e-6);
  CHECK(samples > 9900);
  CHECK(turning_and_scaling > 200);  // the cross terms 2 s_dot R_dot r and s R_ddot r were exercised
}

TEST_CASE("leader_reference: p = o + s R_d r_F with Q_d = R_d about z and omega_d along z", "[reference]") {
  // The shape: any two leaders are s R_z(psi) (r_2 - r_1) apart, with R_z written out here; the
  // anchor (r_F = 0) is the origin; the reference attitude and its rate are the heading's.
  SplitMix64 r(62);
  for (int sched = 0; sched < 100; ++sched) {
    const Schedule s = random_schedule(r);
    for (int k = 0; k < 20; ++k) {
      const double t = r.uniform(0.0, end_of(s));
      const Vec3 r1 = random_vec(r), r2 = random_vec(r);
      const FormationState f = evaluate(s, t);
      const LeaderReference x1 = leader_reference(f, r1), x2 = leader_reference(f, r2);
      const double c = std::cos(f.heading), sn = std::sin(f.heading);
      Mat3 Rz;
      Rz << c, -sn, 0, sn, c, 0, 0, 0, 1;
      REQUIRE((x2.p_W - x1.p_W - f.scale * Rz * (r2 - r1)).norm() < 1e-12 * std::max(1.0, (r2 - r1).norm()));
      REQUIRE((leader_reference(f, Vec3::Zero()).p_W - f.origin).norm() < 1e-15 * std::max(1.0, f.origin.norm()));
      REQUIRE((x1.q_WD.toRotationMatrix() - Rz).norm() < 1e-14);
      REQUIRE((x1.omega_D - f.heading_dot * Vec3::UnitZ()).norm() == 0.0);
      REQUIRE((x1.domega_D - f.heading_ddot * Vec3::UnitZ()).norm() == 0.0);
      // The anchor moves with the base velocity plus the altitude changes only.
      REQUIRE((f.origin_dot - s.base_velocity_W).head<2>().norm() < 1e-15);
    }
    // At the end of the run every manoeuvre is complete: scale, heading and depth are the sums.
    const FormationState f = evaluate(s, end_of(s));
    double scale = s.initial_scale, heading = s.initial_heading, dz = 0.0;
    for (const Phase& ph : s.phases) {
      if (ph.scale) scale = ph.scale->value;
      if (ph.heading) heading += ph.heading->value;
      if (ph.altitude) dz += ph.altitude->value;
    }
    CHECK(f.scale == Approx(scale).epsilon(1e-14));
    CHECK(f.heading == Approx(heading).margin(1e-14));
    CHECK(f.origin.z() == Approx(s.origin_W.z() + end_of(s) * s.base_velocity_W.z() + dz).margin(1e-12));
    CHECK(f.scale_dot == 0.0);
    CHECK(f.heading_dot == 0.0);
    CHECK(f.heading_ddot == 0.0);
  }
}

TEST_CASE("leader_reference: position velocity acceleration and the heading rates are continuous at every manoeuvre's start and end", "[reference]") {
  // The quintic smoothstep makes the acceleration and angular acceleration continuous. Across
  // tb - d, tb + d with d = 1e-7 s a continuous quantity changes by at most 2 d sup|f'|
  // (< 2e-7 m/s^2 for a, with |a'| < ~100); a cubic smoothstep would jump a by
  // 6 delta / duration^2, and omega_d_dot by as much, orders of magnitude above.
  SplitMix64 r(63);
  const double d = 1e-7;
  double worst = 0.0;
  int boundaries_seen = 0;
  for (int sched = 0; sched < 200; ++sched) {
    const Schedule s = random_schedule(r);
    const Vec3 r_F = random_vec(r);
    for (const double tb : boundaries(s)) {
      if (tb - d < 0.0) continue;
      const LeaderReference lo = leader_reference(evaluate(s, tb - d), r_F);
      const LeaderReference hi = leader_reference(evaluate(s, tb + d), r_F);
      worst = std::max({worst, (hi.p_W - lo.p_W).norm(), (hi.v_W - lo.v_W).norm(), (hi.a_W - lo.a_W).norm(),
                        (hi.omega_D - lo.omega_D).norm(), (hi.domega_D - lo.domega_D).norm()});
      ++boundaries_seen;
    }
  }
  INFO("worst change across a boundary " << worst << " over " << boundaries_seen << " boundaries");
  CHECK(worst < 1e-5);
  CHECK(boundaries_seen > 500);
}

TEST_CASE("decelerated: the last reference brought to hover continuously with consistent derivatives", "[reference]") {
  LeaderReference last;
  last.p_W = Vec3(1.0, -2.0, -3.0);
  last.v_W = Vec3(1.0, 0.5, -0.2);
  last.a_W = Vec3(0.3, 0.0, 0.0);
  last.q_WD = Quat(Eigen::AngleAxisd(0.4, Vec3::UnitZ()));
  last.omega_D = Vec3(0.0, 0.0, 0.1);
  last.domega_D = Vec3(0.0, 0.0, -0.02);
  const double tau = kReferenceDecay_s;
  // At once: the last reference itself, its acceleration and omega_d's rate included.
  const LeaderReference r0 = decelerated(last, 0.0);
  CHECK(r0.p_W == last.p_W);
  CHECK(r0.v_W == last.v_W);
  CHECK((r0.a_W - last.a_W).norm() < 1e-15);
  CHECK(r0.q_WD.angularDistance(last.q_WD) < 1e-15);
  CHECK(r0.omega_D.z() == last.omega_D.z());
  CHECK(std::abs(r0.domega_D.z() - last.domega_D.z()) < 1e-15);
  // A reference merely late (a few control periods) is the last one carried forward, to second
  // order: the error is the jerk's, below (v0/tau^2 + 2 a0/tau) t^3 / 6.
  for (const double t : {0.005, 0.025}) {
    const LeaderReference r = decelerated(last, t);
    const Vec3 carried = last.p_W + t * last.v_W + 0.5 * t * t * last.a_W;
    const double bound = (last.v_W.norm() / (tau * tau) + 2.0 * last.a_W.norm() / tau) * t * t * t / 6.0;
    INFO("t " << t << ": " << (r.p_W - carried).norm() << " against " << bound);
    CHECK((r.p_W - carried).norm() < 1.01 * bound);
    CHECK((r.v_W - (last.v_W + t * last.a_W)).norm() < 1.01 * 3.0 * bound / t);
  }
  // Each quantity the derivative of the one before, at several times (central differences).
  const double h = 1e-5;
  for (const double t : {0.1, 0.7, 2.0, 5.0}) {
    const LeaderReference a = decelerated(last, t - h), b = decelerated(last, t), c = decelerated(last, t + h);
    CHECK(((c.p_W - a.p_W) / (2 * h) - b.v_W).norm() < 1e-8);
    CHECK(((c.v_W - a.v_W) / (2 * h) - b.a_W).norm() < 1e-8);
    const double dpsi = 2.0 * std::atan2((a.q_WD.conjugate() * c.q_WD).z(), (a.q_WD.conjugate() * c.q_WD).w());
    CHECK(dpsi / (2 * h) == Approx(b.omega_D.z()).epsilon(1e-6));
  }
  // Then at rest, 2 v0 tau + a0 tau^2 and 2 omega0 tau + domega0 tau^2 further on.
  const LeaderReference end = decelerated(last, 40.0);
  CHECK(end.v_W.norm() < 1e-15);
  CHECK(end.a_W.norm() < 1e-15);
  CHECK((end.p_W - (last.p_W + 2.0 * tau * last.v_W + tau * tau * last.a_W)).norm() < 1e-12);
  CHECK(end.q_WD.angularDistance(Quat(Eigen::AngleAxisd(0.4 + 0.1 * 2.0 * tau - 0.02 * tau * tau, Vec3::UnitZ()))) < 1e-12);
}

TEST_CASE("A base velocity in the formation frame turns with the heading and the origin integrates it", "[reference][turn]") {
  Scenario s = load_scenario(std::string(BSW_SOURCE_DIR) + "/scenarios/square.yaml");
  s.schedule.velocity_turns_with_heading = true;
  // Derivatives consistent by central differences, across the turn (150-180 s) and outside it.
  for (const double t : {10.0, 149.9, 150.2, 160.0, 165.0, 179.9, 185.0, 205.0}) {
    const double h = 1e-4;
    const FormationState f = evaluate(s.schedule, t), a = evaluate(s.schedule, t - h), b = evaluate(s.schedule, t + h);
    INFO("t = " << t);
    CHECK(((b.origin - a.origin) / (2 * h) - f.origin_dot).norm() < 1e-7);
    CHECK(((b.origin_dot - a.origin_dot) / (2 * h) - f.origin_ddot).norm() < 1e-6);
  }
  // Before the turn it flies along +x, after it along +y (the 90 degree heading).
  CHECK((evaluate(s.schedule, 100.0).origin_dot.head<2>() - Eigen::Vector2d(0.5, 0.0)).norm() < 1e-12);
  CHECK((evaluate(s.schedule, 200.0).origin_dot.head<2>() - Eigen::Vector2d(0.0, 0.5)).norm() < 1e-12);
  // The origin at 200 s: 150 s along x, the turn's arc, 20 s along y. The arc of a smoothstep
  // heading from 0 to 90 degrees over 30 s, integrated here by a 20000-step midpoint rule.
  double cx = 0.0, cy = 0.0;
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    const double tau = 150.0 + 30.0 * (k + 0.5) / n;
    const double psi = evaluate(s.schedule, tau).heading;
    cx += std::cos(psi) * 30.0 / n;
    cy += std::sin(psi) * 30.0 / n;
  }
  const Vec3 expect = s.schedule.origin_W + 0.5 * Vec3(150.0 + cx, cy + 20.0, 0.0) + Vec3(0, 0, 2.0);  // +2 m: the descent
  CHECK((evaluate(s.schedule, 200.0).origin - expect).norm() < 1e-8);
  // The world-frame default keeps flying along +x.
  s.schedule.velocity_turns_with_heading = false;
  CHECK((evaluate(s.schedule, 200.0).origin_dot.head<2>() - Eigen::Vector2d(0.5, 0.0)).norm() < 1e-15);
}

TEST_CASE("square.yaml with base_velocity_frame: formation passes every phase and ends flying along +y", "[simulation][turn]") {
  Scenario s = load_scenario(std::string(BSW_SOURCE_DIR) + "/scenarios/square.yaml");
  s.schedule.velocity_turns_with_heading = true;
  const RunSummary r = simulate(s, {});
  for (const auto& ph : r.phases) INFO(ph.name << ": bearing " << ph.max_bearing_error_end);
  CHECK(r.pass());
  Simulation sim(s);
  while (sim.time() < 210.0 - 1e-9) sim.step();
  for (const RigidBodyState& x : sim.states()) CHECK((x.v_W - Vec3(0.0, 0.5, 0.0)).norm() < 1e-2);
}

namespace {
/// a - b wrapped to (-pi, pi].
double angle_between(double a, double b) { return std::remainder(a - b, 2.0 * kPi); }

Schedule path_schedule(Path::Shape shape, bool left = false) {
  Schedule s;
  s.origin_W = Vec3(1.0, -2.0, -3.0);
  s.initial_heading = 0.3;
  s.path.shape = shape;
  s.path.left = left;
  s.path.radius_m = 10.0, s.path.speed_m_s = 0.5;
  s.path.size_m = 10.0, s.path.period_s = 120.0;
  s.path.ramp_s = 20.0;
  s.phases.push_back(Phase{"all", 0.0, 400.0, {}, {}, {}});
  return s;
}
}  // namespace

TEST_CASE("A path: the circle and the figure eight start from rest with consistent derivatives and the tangent's heading", "[reference][path]") {
  for (const auto& [shape, left] : {std::pair{Path::Shape::circle, false}, std::pair{Path::Shape::circle, true},
                                    std::pair{Path::Shape::figure_eight, false}}) {
    const Schedule s = path_schedule(shape, left);
    INFO(to_string(shape) << (left ? " left" : ""));
    // At rest where the anchor starts, heading the initial heading, no acceleration.
    const FormationState f0 = evaluate(s, 0.0);
    CHECK((f0.origin - s.origin_W).norm() == 0.0);
    CHECK(f0.origin_dot.norm() == 0.0);
    CHECK(f0.origin_ddot.norm() == 0.0);
    CHECK(f0.heading == s.initial_heading);
    CHECK(f0.heading_dot == 0.0);
    // Each quantity the derivative of the one before (central differences), in the ramp, across
    // its end and long after; level flight throughout.
    const double h = 1e-4;
    for (const double t : {0.5, 7.0, 19.99, 20.0, 20.01, 45.0, 131.3, 377.7}) {
      const FormationState a = evaluate(s, t - h), b = evaluate(s, t), c = evaluate(s, t + h);
      INFO("t " << t);
      CHECK(((c.origin - a.origin) / (2 * h) - b.origin_dot).norm() < 1e-6);
      CHECK(((c.origin_dot - a.origin_dot) / (2 * h) - b.origin_ddot).norm() < 1e-6);
      CHECK(std::abs(angle_between(c.heading, a.heading) / (2 * h) - b.heading_dot) < 1e-7);
      CHECK(std::abs((c.heading_dot - a.heading_dot) / (2 * h) - b.heading_ddot) < 1e-7);
      CHECK(b.origin.z() == s.origin_W.z());
      // The formation heads along its path.
      CHECK(std::abs(angle_between(std::atan2(b.origin_dot.y(), b.origin_dot.x()), b.heading)) < 1e-9);
    }
    // Continuous: no step in the acceleration or the heading's, anywhere in 400 s at 10 ms.
    double worst_jump = 0.0, worst_turn = 0.0;
    FormationState prev = f0;
    for (int k = 1; k <= 40000; ++k) {
      const FormationState f = evaluate(s, 0.01 * k);
      worst_jump = std::max(worst_jump, (f.origin_ddot - prev.origin_ddot).norm());
      worst_turn = std::max(worst_turn, std::abs(f.heading - prev.heading));
      prev = f;
    }
    CHECK(worst_jump < 1e-3);   // the largest acceleration is 0.05 m/s^2 (circle) or 0.07 (figure eight)
    // 0.01 s at 0.05 rad/s (circle) or 0.166 rad/s (the figure eight's sharpest, at phi = 3 pi / 4)
    // at most: the heading never wraps.
    CHECK(worst_turn < (shape == Path::Shape::circle ? 5.1e-4 : 1.7e-3));
  }
  // The circle: at its speed on its radius after the ramp, about the centre on its right
  // (seen along the initial heading), a full turn every 2 pi r / v; the heading grows without
  // wrapping (the reference's quaternion stays continuous through 2 pi).
  {
    const Schedule s = path_schedule(Path::Shape::circle);
    const Vec3 centre = s.origin_W + 10.0 * Vec3(-std::sin(0.3), std::cos(0.3), 0.0);
    for (const double t : {20.0, 60.0, 300.0}) {
      const FormationState f = evaluate(s, t);
      CHECK(f.origin_dot.norm() == Approx(0.5).epsilon(1e-12));
      CHECK((f.origin - centre).norm() == Approx(10.0).epsilon(1e-12));
      CHECK(f.heading_dot == Approx(0.05).epsilon(1e-12));
    }
    const double turn = 2.0 * kPi * 10.0 / 0.5;
    CHECK((evaluate(s, 100.0 + turn).origin - evaluate(s, 100.0).origin).norm() < 1e-9);
    CHECK(evaluate(s, 100.0 + turn).heading - evaluate(s, 100.0).heading == Approx(2.0 * kPi).epsilon(1e-12));
    const Schedule l = path_schedule(Path::Shape::circle, true);
    CHECK(evaluate(l, 60.0).heading_dot == Approx(-0.05).epsilon(1e-12));
  }
  // start_s: at rest until then, and from there the same path, delayed.
  {
    const Schedule s = path_schedule(Path::Shape::circle);
    Schedule late = s;
    late.path.start_s = 30.0;
    for (const double t : {0.0, 12.0, 30.0}) {
      const FormationState f = evaluate(late, t);
      CHECK(f.origin == s.origin_W);
      CHECK(f.origin_dot.norm() + f.origin_ddot.norm() + std::abs(f.heading_dot) == 0.0);
      CHECK(f.heading == s.initial_heading);
    }
    for (const double t : {30.5, 47.0, 200.0}) {
      CHECK((evaluate(late, t).origin - evaluate(s, t - 30.0).origin).norm() < 1e-12);
      CHECK(evaluate(late, t).heading == Approx(evaluate(s, t - 30.0).heading).epsilon(1e-14));
    }
  }
  // The figure eight: back where it was, with the same heading, after every loop (no net turn).
  {
    const Schedule s = path_schedule(Path::Shape::figure_eight);
    for (const double t : {25.0, 90.0}) {
      const FormationState a = evaluate(s, t), b = evaluate(s, t + 120.0);
      CHECK((a.origin - b.origin).norm() < 1e-9);
      CHECK(std::abs(a.heading - b.heading) < 1e-9);
    }
    // |c|^2 = A^2 sin^2 phi (1 + cos^2 phi): A away at most, at the ends of the loops.
    double far = 0.0;
    for (int k = 0; k <= 1200; ++k) far = std::max(far, (evaluate(s, 20.0 + 0.1 * k).origin - s.origin_W).norm());
    CHECK(far == Approx(10.0).epsilon(1e-4));
  }
}

TEST_CASE("A path through waypoints: through every one in order with a continuous acceleration and the tangent's heading and at rest at the last", "[reference][path]") {
  Schedule s;
  s.origin_W = Vec3(1.0, -2.0, -3.0);
  s.initial_heading = 0.3;
  s.path.speed_m_s = 0.5;
  s.path.ramp_s = 10.0;
  s.path.start_s = 5.0;
  // A slalom, then a turn of more than half a circle and back: the heading must leave atan2's range.
  set_waypoints(&s.path, {{8.0, 4.0}, {14.0, 9.0}, {20.0, 4.0}, {16.0, -2.0}, {10.0, -1.0}, {4.0, -6.0}, {-1.0, -3.0}, {-3.0, 3.0}}, s.initial_heading);
  REQUIRE(s.path.shape == Path::Shape::waypoints);
  const double length = s.path.end();
  double chords = std::hypot(8.0, 4.0);
  for (size_t k = 1; k < s.path.points.size(); ++k) {
    chords += std::hypot(s.path.points[k][0] - s.path.points[k - 1][0], s.path.points[k][1] - s.path.points[k - 1][1]);
  }
  CHECK(length == Approx(chords).epsilon(1e-14));
  // At rest until start_s, along the initial heading.
  const FormationState f0 = evaluate(s, 0.0);
  CHECK(f0.origin == s.origin_W);
  CHECK(f0.origin_dot.norm() + f0.origin_ddot.norm() + std::abs(f0.heading_dot) == 0.0);
  CHECK(f0.heading == Approx(s.initial_heading).epsilon(1e-15));
  // The time it comes to rest: the ramps take w T / 2 each, the cruise the rest.
  const double t_rest = s.path.start_s + s.path.ramp_s + length / s.path.speed_m_s;
  // Every waypoint is on the path, in order: the closest approach to each, searched at 10 ms, is
  // within the step's travel, and the times increase.
  double t_prev = 0.0;
  for (const auto& q : s.path.points) {
    const Vec3 w = s.origin_W + Vec3(q[0], q[1], 0.0);
    double best = INFINITY, t_best = 0.0;
    for (double t = t_prev; t <= t_rest + 1.0; t += 0.01) {
      const double d = (evaluate(s, t).origin - w).norm();
      if (d < best) best = d, t_best = t;
    }
    INFO("waypoint " << q[0] << ", " << q[1]);
    CHECK(best < 0.003);
    CHECK(t_best > t_prev);
    t_prev = t_best;
  }
  // At rest at the last waypoint from t_rest on, holding its heading.
  const Vec3 last = s.origin_W + Vec3(s.path.points.back()[0], s.path.points.back()[1], 0.0);
  for (const double t : {t_rest + 1e-9, t_rest + 50.0}) {  // (t_rest itself, rounded, may fall a hair before)
    const FormationState f = evaluate(s, t);
    CHECK((f.origin - last).norm() < 1e-9);
    CHECK(f.origin_dot.norm() + f.origin_ddot.norm() + std::abs(f.heading_dot) + std::abs(f.heading_ddot) == 0.0);
    CHECK(f.heading == evaluate(s, t_rest + 100.0).heading);
  }
  // Derivatives consistent (central differences) in the ramps, at cruise, and across the knots.
  const double h = 1e-4;
  std::vector<double> times = {5.5, 12.0, 14.99, 15.0, 15.01, t_rest - 9.0, t_rest - 0.5};
  for (size_t k = 1; k < s.path.spline.s.size() - 1; ++k) {
    // the knot's time at cruise: phi = w (t - start - T/2)
    const double t_knot = s.path.start_s + 0.5 * s.path.ramp_s + s.path.spline.s[k] / s.path.speed_m_s;
    for (const double dt : {-0.01, 0.0, 0.01}) times.push_back(t_knot + dt);
  }
  for (size_t n = 0; n < times.size(); ++n) {
    const double t = times[n];
    const FormationState a = evaluate(s, t - h), b = evaluate(s, t), c = evaluate(s, t + h);
    INFO("t " << t);
    CHECK(((c.origin - a.origin) / (2 * h) - b.origin_dot).norm() < 1e-6);
    CHECK(((c.origin_dot - a.origin_dot) / (2 * h) - b.origin_ddot).norm() < 1e-6);
    // On a knot the heading acceleration steps, and the central difference is off by about
    // h |step| / 4 (measured steps up to 0.03 rad/s^2).
    const bool on_knot = n >= 7 && (n - 7) % 3 == 1;
    CHECK(std::abs(angle_between(c.heading, a.heading) / (2 * h) - b.heading_dot) < (on_knot ? 2e-6 : 1e-7));
    CHECK(b.origin.z() == s.origin_W.z());
    CHECK(std::abs(angle_between(std::atan2(b.origin_dot.y(), b.origin_dot.x()), b.heading)) < 1e-9);
  }
  // Continuous at 10 ms everywhere: no step in the acceleration, the heading or its rate (the
  // heading acceleration steps at the knots, where the spline's third derivative does). The speed
  // stays near the chord rate.
  double worst_jump = 0.0, worst_turn = 0.0, worst_rate_jump = 0.0, fastest = 0.0, slowest = INFINITY;
  FormationState prev = f0;
  for (int k = 1; k <= static_cast<int>((t_rest + 10.0) * 100.0); ++k) {
    const double t = 0.01 * k;
    const FormationState f = evaluate(s, t);
    worst_jump = std::max(worst_jump, (f.origin_ddot - prev.origin_ddot).norm());
    worst_turn = std::max(worst_turn, std::abs(f.heading - prev.heading));
    worst_rate_jump = std::max(worst_rate_jump, std::abs(f.heading_dot - prev.heading_dot));
    if (t > s.path.start_s + s.path.ramp_s && t < t_rest - s.path.ramp_s) {
      fastest = std::max(fastest, f.origin_dot.norm());
      slowest = std::min(slowest, f.origin_dot.norm());
    }
    prev = f;
  }
  INFO("speed at cruise " << slowest << " - " << fastest << " m/s, largest steps per 10 ms: acceleration " << worst_jump
       << ", heading " << worst_turn << ", heading rate " << worst_rate_jump);
  CHECK(worst_jump < 2e-3);
  CHECK(worst_turn < 3e-3);  // 0.2 rad/s at the sharpest: the heading never wraps
  CHECK(worst_rate_jump < 5e-4);
  CHECK(slowest > 0.4);
  CHECK(fastest < 0.6);
  // The heading turned past pi from the start: the path's own net turn, unwrapped.
  const double net = evaluate(s, t_rest).heading - s.initial_heading;
  const Vec3 v_end = evaluate(s, t_rest - 1.0).origin_dot;
  CHECK(std::abs(std::remainder(net + s.initial_heading - std::atan2(v_end.y(), v_end.x()), 2.0 * kPi)) < 1e-6);
  CHECK(std::abs(net) > kPi);
}

TEST_CASE("A path: the loader reads schedule.path and refuses what cannot go with it", "[reference][path][scenario]") {
  const Scenario s = load_scenario(std::string(BSW_SOURCE_DIR) + "/scenarios/circle.yaml");
  CHECK(s.schedule.path.shape == Path::Shape::circle);
  CHECK(s.schedule.path.rate() == Approx(0.05));
  CHECK(s.schedule.base_velocity_W.norm() == 0.0);
  const Scenario e = load_scenario(std::string(BSW_SOURCE_DIR) + "/scenarios/figure_eight.yaml");
  CHECK(e.schedule.path.shape == Path::Shape::figure_eight);
  CHECK(e.schedule.path.rate() == Approx(2.0 * kPi / 180.0));
  CHECK(load_scenario(std::string(BSW_SOURCE_DIR) + "/scenarios/square.yaml").schedule.path.shape == Path::Shape::none);
  const std::string base = test::shipped_scenario("circle.yaml");
  const auto answer = [&](const std::string& a, const std::string& b) { return test::loader_answer(base, a, b, "c.yaml"); };
  CHECK_THAT(answer("shape: circle", "shape: spiral"), Catch::Contains("schedule.path.shape: expected circle, figure_eight or waypoints, got 'spiral'"));
  CHECK_THAT(answer("radius: 10.0", "radius: -1"), Catch::Contains("schedule.path.radius: must be positive"));
  CHECK_THAT(answer("speed: 0.5", "speed: 0"), Catch::Contains("schedule.path.speed: must be positive"));
  CHECK_THAT(answer("turn: right", "turn: up"), Catch::Contains("schedule.path.turn: expected right or left, got 'up'"));
  CHECK_THAT(answer("ramp_s: 20.0}", "ramp_s: -1.0}"), Catch::Contains("schedule.path.ramp_s: must not be negative"));
  CHECK_THAT(answer("radius: 10.0", "size: 10.0"), Catch::Contains("schedule.path.size: unknown key"));
  CHECK_THAT(answer("schedule:\n", "schedule:\n  base_velocity: [0.5, 0.0, 0.0]\n"),
             Catch::Contains("schedule.base_velocity: not with schedule.path"));
  CHECK_THAT(answer("scale: {to: 0.5, duration: 5.0}}", "heading: {delta_deg: 90.0, duration: 5.0}}"),
             Catch::Contains("schedule.phases[1].heading: not with schedule.path: the formation's heading follows the path's tangent"));
  CHECK(answer("turn: right", "turn: left") == "accepted");
  CHECK(answer("shape: circle, radius: 10.0, speed: 0.5, turn: right", "shape: figure_eight, size: 10.0, period_s: 60") == "accepted");
  // The attitude feed-forward: followers' only, within [0, 1]; the leaders' tracking has none.
  const Scenario c = load_scenario(std::string(BSW_SOURCE_DIR) + "/scenarios/circle.yaml");
  CHECK(c.sync.accel_feedforward == 1.0);
  CHECK(c.leader_attitude.accel_feedforward == 0.0);
  CHECK(c.formation.rotating_frame);
  CHECK_THAT(answer("accel_feedforward: 1}", "accel_feedforward: 1.5}"), Catch::Contains("gains.attitude.accel_feedforward: must be within [0, 1]"));
  CHECK_THAT(answer("accel_feedforward: 1}", "accel_feedforward: -0.1}"), Catch::Contains("gains.attitude.accel_feedforward: must be within [0, 1]"));
  CHECK_THAT(answer("accel_feedforward: 1}", "accel_feedforward: 1}\n  leader_attitude: {kq: 1.0, accel_feedforward: 1}"),
             Catch::Contains("gains.leader_attitude.accel_feedforward: unknown key"));
  CHECK(answer("accel_feedforward: 1}", "accel_feedforward: 0.5}") == "accepted");
  // Waypoints: the loader's own refusals, and set_waypoints' reasons under schedule.path.
  const std::string wp = test::shipped_scenario("waypoints.yaml");
  const auto w = [&](const std::string& a, const std::string& b) { return test::loader_answer(wp, a, b, "w.yaml"); };
  const std::string pts = "points: [[8.0, 3.0], [14.0, 8.0], [20.0, 3.0], [26.0, -3.0], [32.0, 0.0]]";
  CHECK(w(pts, pts) == "accepted");
  CHECK_THAT(w(pts, "points: []"), Catch::Contains("schedule.path.points: expected a non-empty list of [x, y] points"));
  CHECK_THAT(w(pts, "points: [[8.0, 3.0, 1.0]]"), Catch::Contains("schedule.path.points[0]: expected [x, y]"));
  CHECK_THAT(w(pts, "points: [[8.0, 3.0], [8.0, 3.0]]"), Catch::Contains("schedule.path: waypoint 2 is less than 1 mm from waypoint 1"));
  CHECK_THAT(w(pts, "points: [[0.0, 0.0]]"), Catch::Contains("schedule.path: waypoint 1 is less than 1 mm from the start"));
  CHECK_THAT(w(pts, "points: [[5.0, 0.0]]"), Catch::Contains("schedule.path: the path (5 m) is shorter than its two ramps at full speed (speed x ramp_s = 6 m)"));
  // Back on itself: the spline must nearly stop to turn round.
  CHECK_THAT(w(pts, "points: [[10.0, 0.0], [0.0, 0.01]]"), Catch::Contains("schedule.path: the spline through these waypoints nearly stops"));
  CHECK_THAT(w("speed: 0.3", "speed: -0.3"), Catch::Contains("schedule.path.speed: must be positive"));
  CHECK_THAT(w("speed: 0.3", "speed: 0.3, size: 2"), Catch::Contains("schedule.path.size: unknown key"));
  const Scenario sw = load_scenario(std::string(BSW_SOURCE_DIR) + "/scenarios/waypoints.yaml");
  CHECK(sw.schedule.path.shape == Path::Shape::waypoints);
  CHECK(sw.schedule.path.points.size() == 5);
  CHECK(sw.schedule.path.end() == Approx(39.36).epsilon(1e-3));
}
