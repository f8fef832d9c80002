#include "bsw/reference.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <limits>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace bsw {

namespace {
/// Quintic smoothstep s(x) = 10x^3 - 15x^4 + 6x^5 and its first two derivatives.
void smoothstep(double x, double* s, double* ds, double* dds) {
  if (x <= 0.0) {
    *s = 0.0, *ds = 0.0, *dds = 0.0;
  } else if (x >= 1.0) {
    *s = 1.0, *ds = 0.0, *dds = 0.0;
  } else {
    const double x2 = x * x;
    *s = x2 * x * (10.0 - 15.0 * x + 6.0 * x2);
    *ds = 30.0 * x2 * (1.0 - 2.0 * x + x2);
    *dds = 60.0 * x * (1.0 - 3.0 * x + 2.0 * x2);
  }
}

/// Adds the contribution of a manoeuvre from `from` to `to` starting at t0.
void apply(double t, double t0, double from, double to, double duration, double* v, double* dv,
           double* ddv) {
  if (t < t0) return;
  double s, ds, dds;
  smoothstep((t - t0) / duration, &s, &ds, &dds);
  const double delta = to - from;
  *v = from + delta * s;
  *dv = delta * ds / duration;
  *ddv = delta * dds / (duration * duration);
}
}  // namespace

namespace {
/// The heading, its rate and acceleration at t (the heading manoeuvres of the schedule alone).
void heading_at(const Schedule& schedule, double t, double* psi, double* dpsi, double* ddpsi) {
  *psi = schedule.initial_heading, *dpsi = 0.0, *ddpsi = 0.0;
  for (const Phase& ph : schedule.phases) {
    if (ph.t_start > t) break;
    if (ph.heading) apply(t, ph.t_start, *psi, *psi + ph.heading->value, ph.heading->duration, psi, dpsi, ddpsi);
  }
}

/// The integral over [0, t] of R(psi(tau)) e_xy, as the 2-vector (integral of cos psi, of sin psi):
/// exact where the heading is constant, Gauss-Legendre (16 points) over each part of a turn.
Eigen::Vector2d heading_integral(const Schedule& schedule, double t) {
  static const double x[8] = {0.0950125098376374, 0.2816035507792589, 0.4580167776572274, 0.6178762444026438,
                              0.7554044083550030, 0.8656312023878318, 0.9445750230732326, 0.9894009349916499};
  static const double w[8] = {0.1894506104550685, 0.1826034150449236, 0.1691565193950025, 0.1495959888165767,
                              0.1246289712555339, 0.0951585116824928, 0.0622535239024733, 0.0271524594117541};
  // The boundaries: where a turn starts and ends.
  std::vector<double> cuts = {0.0, t};
  for (const Phase& ph : schedule.phases) {
    if (!ph.heading) continue;
    for (const double c : {ph.t_start, ph.t_start + ph.heading->duration}) {
      if (c > 0.0 && c < t) cuts.push_back(c);
    }
  }
  std::sort(cuts.begin(), cuts.end());
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  double psi, dpsi, ddpsi;
  for (size_t k = 0; k + 1 < cuts.size(); ++k) {
    const double a = cuts[k], b = cuts[k + 1], half = 0.5 * (b - a), mid = 0.5 * (a + b);
    if (half <= 0.0) continue;
    heading_at(schedule, mid, &psi, &dpsi, &ddpsi);
    if (dpsi == 0.0) {  // constant heading over the piece
      sum += (b - a) * Eigen::Vector2d(std::cos(psi), std::sin(psi));
      continue;
    }
    for (int i = 0; i < 8; ++i) {
      for (const double s : {-x[i], x[i]}) {
        heading_at(schedule, mid + half * s, &psi, &dpsi, &ddpsi);
        sum += (half * w[i]) * Eigen::Vector2d(std::cos(psi), std::sin(psi));
      }
    }
  }
  return sum;
}
}  // namespace

double Path::rate() const {
  switch (shape) {
    case Shape::circle: return speed_m_s / radius_m;
    case Shape::figure_eight: return 2.0 * kPi / period_s;
    case Shape::waypoints: return speed_m_s;
    case Shape::none: break;
  }
  return 0.0;
}

const char* to_string(Path::Shape s) {
  switch (s) {
    case Path::Shape::circle: return "circle";
    case Path::Shape::figure_eight: return "figure_eight";
    case Path::Shape::waypoints: return "waypoints";
    case Path::Shape::none: break;
  }
  return "none";
}

namespace {
/// The path's parameter at t, its rate and acceleration: 0 until start_s, then the rate rises by
/// the quintic smoothstep over ramp_s (phi is its integral, w T (u^6 - 3u^5 + 5/2 u^4) with u = t / T), then
/// stays at the full rate w.
void path_parameter(const Path& p, double t_run, double* phi, double* dphi, double* ddphi) {
  const double w = p.rate(), T = std::max(0.0, p.ramp_s), t = t_run - p.start_s;
  if (t <= 0.0) {
    *phi = 0.0, *dphi = 0.0, *ddphi = 0.0;
    return;
  }
  if (const double end = p.end(); end > 0.0) {
    // A path that ends: the rate falls over the last ramp_s as it rose (set_waypoints checked
    // that end >= w T), and phi comes to rest at its end.
    const double t_down = T + (end - w * T) / w;
    if (t >= t_down + T) {
      *phi = end, *dphi = 0.0, *ddphi = 0.0;
      return;
    }
    if (t > t_down && T > 0.0) {
      const double u = (t - t_down) / T, u4 = u * u * u * u;
      double s, ds, dds;
      smoothstep(u, &s, &ds, &dds);
      *phi = end - 0.5 * w * T + w * T * (u - u4 * (u * u - 3.0 * u + 2.5));
      *dphi = w * (1.0 - s);
      *ddphi = -w * ds / T;
      return;
    }
  }
  if (t >= T) {
    *phi = w * (t - 0.5 * T), *dphi = w, *ddphi = 0.0;
    return;
  }
  const double u = std::max(0.0, t / T), u4 = u * u * u * u;
  double s, ds, dds;
  smoothstep(u, &s, &ds, &dds);
  *phi = w * T * u4 * (u * u - 3.0 * u + 2.5);
  *dphi = w * s;
  *ddphi = w * ds / T;
}

/// The path's curve at phi, in its own plane: the point, dc/dphi and d2c/dphi2; its tangent's
/// angle theta, continuous in phi, and d theta/d phi, d2 theta/d phi2.
struct PlaneCurve {
  Eigen::Vector2d c, d1, d2;
  double theta = 0.0, dtheta = 0.0, ddtheta = 0.0;
};
/// The tangent's angle, continuous along the path: `raw` (atan2's, in (-pi, pi]) taken to the turn
/// nearest the unwrapped angle `near`.
double unwrap_near(double raw, double near) { return near + std::remainder(raw - near, 2.0 * kPi); }

/// The waypoint spline at chord length s: the point and its first three derivatives.
void spline_at(const Path::Spline& sp, double s, size_t* seg, Eigen::Vector2d* c, Eigen::Vector2d* d1, Eigen::Vector2d* d2,
               Eigen::Vector2d* d3) {
  s = std::clamp(s, 0.0, sp.s.back());
  const size_t i = std::min<size_t>(sp.s.size() - 2, static_cast<size_t>(std::upper_bound(sp.s.begin(), sp.s.end(), s) - sp.s.begin()) - 1);
  const double h = sp.s[i + 1] - sp.s[i], a = sp.s[i + 1] - s, b = s - sp.s[i];
  for (int d = 0; d < 2; ++d) {
    const double m0 = sp.m[i][static_cast<size_t>(d)], m1 = sp.m[i + 1][static_cast<size_t>(d)];
    const double y0 = sp.y[i][static_cast<size_t>(d)], y1 = sp.y[i + 1][static_cast<size_t>(d)];
    (*c)(d) = m0 * a * a * a / (6.0 * h) + m1 * b * b * b / (6.0 * h) + (y0 / h - m0 * h / 6.0) * a + (y1 / h - m1 * h / 6.0) * b;
    (*d1)(d) = -m0 * a * a / (2.0 * h) + m1 * b * b / (2.0 * h) + (y1 - y0) / h - (m1 - m0) * h / 6.0;
    (*d2)(d) = m0 * a / h + m1 * b / h;
    (*d3)(d) = (m1 - m0) / h;
  }
  *seg = i;
}

/// The tangent's angle and its first two derivatives by the parameter, from the curve's first
/// three derivatives; `theta` is atan2's.
void tangent_angle(const Eigen::Vector2d& d1, const Eigen::Vector2d& d2, const Eigen::Vector2d& d3, double* theta, double* dtheta,
                   double* ddtheta) {
  *theta = std::atan2(d1.y(), d1.x());
  const double n = d1.x() * d2.y() - d1.y() * d2.x(), d = d1.squaredNorm();
  const double dn = d1.x() * d3.y() - d1.y() * d3.x(), dd = 2.0 * d1.dot(d2);
  *dtheta = n / d;
  *ddtheta = (dn * d - n * dd) / (d * d);
}

PlaneCurve curve_at(const Path& p, double phi) {
  PlaneCurve k;
  if (p.shape == Path::Shape::waypoints) {
    const Path::Spline& sp = p.spline;
    size_t i = 0;
    Eigen::Vector2d d3;
    const double s = std::clamp(phi, 0.0, sp.s.back());
    spline_at(sp, s, &i, &k.c, &k.d1, &k.d2, &d3);
    tangent_angle(k.d1, k.d2, d3, &k.theta, &k.dtheta, &k.ddtheta);
    // Unwrapped against the sampled angle just before s in its segment.
    const double h = sp.s[i + 1] - sp.s[i];
    const int j = std::clamp(static_cast<int>((s - sp.s[i]) / h * Path::kThetaSamples), 0, Path::kThetaSamples - 1);
    k.theta = unwrap_near(k.theta, sp.theta[i * Path::kThetaSamples + static_cast<size_t>(j)]);
    return k;
  }
  const double sn = std::sin(phi), cs = std::cos(phi);
  if (p.shape == Path::Shape::circle) {
    const double r = p.radius_m, turn = p.left ? -1.0 : 1.0;  // right: towards +y, the heading increasing (z down)
    k.c = {r * sn, turn * r * (1.0 - cs)};
    k.d1 = {r * cs, turn * r * sn};
    k.d2 = {-r * sn, turn * r * cs};
    k.theta = turn * phi, k.dtheta = turn;
    return k;
  }
  // The lemniscate of Gerono, x = A sin phi, y = A/2 sin 2 phi: its tangent (cos phi, cos 2 phi)
  // turns through [-225, 45] degrees over a loop, so (-y', x') stays within (-135, 135) degrees,
  // clear of atan2's cut.
  const double a = p.size_m, s2 = std::sin(2.0 * phi), c2 = std::cos(2.0 * phi);
  k.c = {a * sn, 0.5 * a * s2};
  k.d1 = {a * cs, a * c2};
  k.d2 = {-a * sn, -2.0 * a * s2};
  const Eigen::Vector2d d3(-a * cs, -4.0 * a * c2);
  tangent_angle(k.d1, k.d2, d3, &k.theta, &k.dtheta, &k.ddtheta);
  k.theta = std::atan2(k.d1.x(), -k.d1.y()) - 0.5 * kPi;
  return k;
}
}  // namespace

void set_waypoints(Path* p, std::vector<std::array<double, 2>> points, double initial_heading) {
  if (points.empty()) throw std::invalid_argument("needs at least one waypoint");
  Path::Spline sp;
  sp.y.push_back({0.0, 0.0});
  sp.s.push_back(0.0);
  for (size_t k = 0; k < points.size(); ++k) {
    const double dx = points[k][0] - sp.y.back()[0], dy = points[k][1] - sp.y.back()[1], h = std::hypot(dx, dy);
    if (!(h >= 1e-3)) {
      throw std::invalid_argument("waypoint " + std::to_string(k + 1) + " is less than 1 mm from " +
                                  (k == 0 ? std::string("the start") : "waypoint " + std::to_string(k)));
    }
    sp.s.push_back(sp.s.back() + h);
    sp.y.push_back(points[k]);
  }
  const size_t n = sp.s.size() - 1;  // segments
  // Second derivatives M: clamped at the start (slope along the heading, unit: chord length),
  // natural at the end (M_n = 0); the tridiagonal system by the Thomas algorithm, per coordinate.
  const double slope[2] = {std::cos(initial_heading), std::sin(initial_heading)};
  sp.m.assign(n + 1, {0.0, 0.0});
  for (int d = 0; d < 2; ++d) {
    const auto du = static_cast<size_t>(d);
    std::vector<double> lo(n + 1, 0.0), di(n + 1, 1.0), up(n + 1, 0.0), rhs(n + 1, 0.0);
    const double h0 = sp.s[1] - sp.s[0];
    di[0] = 2.0 * h0, up[0] = h0, rhs[0] = 6.0 * ((sp.y[1][du] - sp.y[0][du]) / h0 - slope[d]);
    for (size_t i = 1; i < n; ++i) {
      const double ha = sp.s[i] - sp.s[i - 1], hb = sp.s[i + 1] - sp.s[i];
      lo[i] = ha, di[i] = 2.0 * (ha + hb), up[i] = hb;
      rhs[i] = 6.0 * ((sp.y[i + 1][du] - sp.y[i][du]) / hb - (sp.y[i][du] - sp.y[i - 1][du]) / ha);
    }
    // Row n: M_n = 0 (lo, up 0, di 1, rhs 0).
    for (size_t i = 1; i <= n; ++i) {
      const double w = lo[i] / di[i - 1];
      di[i] -= w * up[i - 1];
      rhs[i] -= w * rhs[i - 1];
    }
    sp.m[n][du] = rhs[n] / di[n];
    for (size_t i = n; i-- > 0;) sp.m[i][du] = (rhs[i] - up[i] * sp.m[i + 1][du]) / di[i];
  }
  // The tangent's angle, unwrapped from the initial heading through fine samples of every segment;
  // and the spline's speed along its parameter, which must stay away from a cusp.
  sp.theta.resize(n * Path::kThetaSamples);
  double theta = initial_heading, slowest = INFINITY, slowest_s = 0.0;
  for (size_t i = 0; i < n; ++i) {
    for (int j = 0; j < Path::kThetaSamples; ++j) {
      const double s = sp.s[i] + (sp.s[i + 1] - sp.s[i]) * j / Path::kThetaSamples;
      size_t seg;
      Eigen::Vector2d c, d1, d2, d3;
      spline_at(sp, s, &seg, &c, &d1, &d2, &d3);
      theta = unwrap_near(std::atan2(d1.y(), d1.x()), theta);
      sp.theta[i * Path::kThetaSamples + static_cast<size_t>(j)] = theta;
      for (int q = 0; q < 8; ++q) {  // the speed, more finely
        size_t sq;
        spline_at(sp, s + (sp.s[i + 1] - sp.s[i]) * q / (8.0 * Path::kThetaSamples), &sq, &c, &d1, &d2, &d3);
        if (d1.norm() < slowest) slowest = d1.norm(), slowest_s = s;
      }
    }
  }
  char why[200];
  if (slowest < 0.2) {
    std::snprintf(why, sizeof why,
                  "the spline through these waypoints nearly stops (|dc/ds| = %.3g at %.3g m along it, below 0.2): spread "
                  "the waypoints out or soften the turn", slowest, slowest_s);
    throw std::invalid_argument(why);
  }
  if (p->speed_m_s * p->ramp_s > sp.s.back()) {
    std::snprintf(why, sizeof why, "the path (%.6g m) is shorter than its two ramps at full speed (speed x ramp_s = %.6g m)",
                  sp.s.back(), p->speed_m_s * p->ramp_s);
    throw std::invalid_argument(why);
  }
  p->shape = Path::Shape::waypoints;
  p->points = std::move(points);
  p->spline = std::move(sp);
}

FormationState evaluate(const Schedule& schedule, double t) {
  FormationState f;
  f.scale = schedule.initial_scale;
  f.heading = schedule.initial_heading;
  double dz = 0.0, dz_dot = 0.0, dz_ddot = 0.0;
  for (const Phase& ph : schedule.phases) {
    if (ph.t_start > t) break;
    if (ph.scale) apply(t, ph.t_start, f.scale, ph.scale->value, ph.scale->duration, &f.scale, &f.scale_dot, &f.scale_ddot);
    if (ph.altitude) apply(t, ph.t_start, dz, dz + ph.altitude->value, ph.altitude->duration, &dz, &dz_dot, &dz_ddot);
    if (ph.heading) apply(t, ph.t_start, f.heading, f.heading + ph.heading->value, ph.heading->duration, &f.heading, &f.heading_dot, &f.heading_ddot);
  }
  if (schedule.path.shape != Path::Shape::none) {
    // The curve turned so that its tangent at the start is along the initial heading; the
    // heading follows the tangent.
    double phi, dphi, ddphi;
    path_parameter(schedule.path, t, &phi, &dphi, &ddphi);
    const PlaneCurve k = curve_at(schedule.path, phi), k0 = curve_at(schedule.path, 0.0);
    const Eigen::Rotation2Dd turn(schedule.initial_heading - k0.theta);
    const Eigen::Vector2d p = turn * (k.c - k0.c), v = turn * (k.d1 * dphi), a = turn * (k.d2 * (dphi * dphi) + k.d1 * ddphi);
    f.origin = schedule.origin_W + Vec3(p.x(), p.y(), dz);
    f.origin_dot = Vec3(v.x(), v.y(), dz_dot);
    f.origin_ddot = Vec3(a.x(), a.y(), dz_ddot);
    f.heading = schedule.initial_heading + (k.theta - k0.theta);
    f.heading_dot = k.dtheta * dphi;
    f.heading_ddot = k.ddtheta * dphi * dphi + k.dtheta * ddphi;
    return f;
  }
  const Vec3& v = schedule.base_velocity_W;
  if (!schedule.velocity_turns_with_heading) {
    f.origin = schedule.origin_W + t * v + dz * Vec3::UnitZ();
    f.origin_dot = v + dz_dot * Vec3::UnitZ();
    f.origin_ddot = dz_ddot * Vec3::UnitZ();
    return f;
  }
  // v in the formation frame: o_dot = R(psi) v, o_ddot = psi_dot e3 x R(psi) v.
  const Eigen::Vector2d c = heading_integral(schedule, t);  // integral of (cos psi, sin psi)
  const Vec3 travelled(c.x() * v.x() - c.y() * v.y(), c.y() * v.x() + c.x() * v.y(), t * v.z());
  const Vec3 v_W = yaw_quat(f.heading) * v;
  f.origin = schedule.origin_W + travelled + dz * Vec3::UnitZ();
  f.origin_dot = v_W + dz_dot * Vec3::UnitZ();
  f.origin_ddot = f.heading_dot * Vec3::UnitZ().cross(v_W) + dz_ddot * Vec3::UnitZ();
  return f;
}

LeaderReference leader_reference(const FormationState& f, const Vec3& r_F) {
  LeaderReference ref;
  ref.q_WD = f.orientation();
  const Vec3 r_W = ref.q_WD * r_F;        // R r
  const Vec3 z = Vec3::UnitZ();
  const Vec3 dr_W = f.heading_dot * z.cross(r_W);  // R_dot r = psi_dot S(e3) R r
  const Vec3 ddr_W = f.heading_ddot * z.cross(r_W) + f.heading_dot * z.cross(dr_W);
  ref.p_W = f.origin + f.scale * r_W;
  ref.v_W = f.origin_dot + f.scale_dot * r_W + f.scale * dr_W;
  ref.a_W = f.origin_ddot + f.scale_ddot * r_W + 2.0 * f.scale_dot * dr_W + f.scale * ddr_W;
  // The desired frame rotates about world z, which is also its own z axis.
  ref.omega_D = f.heading_dot * z;
  ref.domega_D = f.heading_ddot * z;
  return ref;
}

LeaderReference frozen(LeaderReference r) {
  r.v_W.setZero();
  r.a_W.setZero();
  r.omega_D.setZero();
  r.domega_D.setZero();
  return r;
}

namespace {

/// x(t) = (x0 + (dx0 + x0 / tau) t) e^(-t/tau), critically damped from x0 with slope dx0: its
/// integral over [0, t], its value and its derivative at t.
struct Decay {
  double integral, value, rate;
};
Decay critically_damped(double x0, double dx0, double t, double tau) {
  const double c = dx0 + x0 / tau, e = std::exp(-t / tau);
  return {x0 * tau * (1.0 - e) + c * tau * (tau - (tau + t) * e), (x0 + c * t) * e, (dx0 - c * t / tau) * e};
}

}  // namespace

LeaderReference decelerated(const LeaderReference& last, double dt_s) {
  const double tau = kReferenceDecay_s, t = std::max(0.0, dt_s);
  LeaderReference r = last;
  for (int k = 0; k < 3; ++k) {
    const Decay d = critically_damped(last.v_W[k], last.a_W[k], t, tau);
    r.p_W[k] = last.p_W[k] + d.integral;
    r.v_W[k] = d.value;
    r.a_W[k] = d.rate;
  }
  // omega_d is about the desired frame's z, which is world z: the heading turns by its integral.
  const Decay w = critically_damped(last.omega_D.z(), last.domega_D.z(), t, tau);
  r.q_WD = (last.q_WD * Quat(Eigen::AngleAxisd(w.integral, Vec3::UnitZ()))).normalized();
  r.omega_D = Vec3(0.0, 0.0, w.value);
  r.domega_D = Vec3(0.0, 0.0, w.rate);
  return r;
}

int phase_at(const Schedule& schedule, double t) {
  int k = 0;
  for (size_t i = 0; i < schedule.phases.size(); ++i) {
    if (schedule.phases[i].t_start <= t) k = static_cast<int>(i);
  }
  return k;
}

const char* to_string(OperatorCommand c) {
  switch (c) {
    case OperatorCommand::resume: return "resume";
    case OperatorCommand::hold: return "hold";
    case OperatorCommand::land: return "land";
  }
  return "?";
}

TimedCommand parse_timed_command(const std::string& text, double control_hz) {
  const auto at = text.find('@');
  if (at == std::string::npos) throw std::invalid_argument("'" + text + "': expected KIND@SECONDS, e.g. hold@60");
  const std::string kind = text.substr(0, at), when = text.substr(at + 1);
  TimedCommand c;
  if (kind == "hold") {
    c.kind = OperatorCommand::hold;
  } else if (kind == "resume") {
    c.kind = OperatorCommand::resume;
  } else if (kind == "land") {
    c.kind = OperatorCommand::land;
  } else {
    throw std::invalid_argument("'" + text + "': unknown command '" + kind + "' (hold, resume, land)");
  }
  size_t used = 0;
  double t = 0.0;
  try {
    t = std::stod(when, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != when.size() || !(t >= 0.0) || !std::isfinite(t)) {
    throw std::invalid_argument("'" + text + "': '" + when + "' is not a time in seconds >= 0");
  }
  c.step = std::llround(t * control_hz);
  return c;
}

ReferenceGenerator::ReferenceGenerator(const Schedule& schedule, double control_hz, std::int64_t first_step)
    : schedule_(schedule), hz_(control_hz), k_sched_(first_step) {}

void ReferenceGenerator::command(const TimedCommand& c) { pending_.push_back(c); }

LeaderReference ReferenceGenerator::Step::leader(const Vec3& r_F) const {
  const LeaderReference moving = leader_reference(f, r_F);
  return held ? frozen(moving) : moving;
}

ReferenceGenerator::Step ReferenceGenerator::next(std::int64_t k) {
  // Commands in the order given; each applies at its step (or now, when that has passed).
  for (auto it = pending_.begin(); it != pending_.end();) {
    if (it->step > k) {
      ++it;
      continue;
    }
    const bool landed = landed_at_ >= 0;
    if (it->kind == OperatorCommand::hold && !landed) held_ = true;
    if (it->kind == OperatorCommand::resume && !landed) held_ = false;
    if (it->kind == OperatorCommand::land && !landed) held_ = true, landed_at_ = k;
    it = pending_.erase(it);
  }
  Step st;
  st.k = k;
  st.schedule_t = static_cast<double>(k_sched_) / hz_;
  st.f = evaluate(schedule_, st.schedule_t);
  st.held = held_;
  st.phase = static_cast<std::uint32_t>(phase_at(schedule_, st.schedule_t));
  if (!held_) ++k_sched_;
  return st;
}

std::string format_schedule_record(const ScheduleRecord& r) {
  return "bsw-schedule 2 step=" + std::to_string(r.step) + " schedule_step=" + std::to_string(r.schedule_step) +
         " held=" + (r.held ? "1" : "0") + " landed=" + (r.landed ? "1" : "0") + " command_seq=" + std::to_string(r.command_seq);
}

std::int64_t restart_schedule_step(const ScheduleRecord& r, double control_hz) {
  return r.schedule_step + (r.held || r.landed ? 0 : std::llround(kReferenceRest_s * control_hz));
}

std::optional<ScheduleRecord> parse_schedule_record(const std::string& line, std::string* error) {
  const auto fail = [&](const std::string& why) -> std::optional<ScheduleRecord> {
    if (error) *error = why;
    return std::nullopt;
  };
  std::istringstream in(line);
  std::string magic, field;
  int version = 0;
  if (!(in >> magic >> version) || magic != "bsw-schedule") return fail("not a schedule record (it starts 'bsw-schedule 2')");
  if (version != 2) return fail("schedule record version " + std::to_string(version) + ", this program reads 2");
  ScheduleRecord r;
  const std::array<const char*, 5> keys = {"step", "schedule_step", "held", "landed", "command_seq"};
  std::array<bool, 5> got{};
  while (in >> field) {
    const auto eq = field.find('=');
    const std::string key = field.substr(0, eq == std::string::npos ? field.size() : eq);
    const std::string value = eq == std::string::npos ? "" : field.substr(eq + 1);
    const auto at = std::find_if(keys.begin(), keys.end(), [&](const char* k) { return key == k; });
    if (at == keys.end()) return fail("unknown key '" + key + "'");
    std::int64_t v = -1;
    const char* end = value.data() + value.size();
    if (value.empty() || std::from_chars(value.data(), end, v).ptr != end || v < 0) return fail("'" + field + "': not a valid value");
    const auto i = static_cast<size_t>(at - keys.begin());
    if ((i == 2 || i == 3) && v > 1) return fail("'" + field + "': 0 or 1");
    if (i == 4 && v > std::numeric_limits<std::uint32_t>::max()) return fail("'" + field + "': beyond a 32-bit sequence number");
    got[i] = true;
    if (i == 0) r.step = v;
    if (i == 1) r.schedule_step = v;
    if (i == 2) r.held = v == 1;
    if (i == 3) r.landed = v == 1;
    if (i == 4) r.command_seq = static_cast<std::uint32_t>(v);
  }
  for (size_t i = 0; i < keys.size(); ++i) {
    if (!got[i]) return fail(std::string("missing '") + keys[i] + "'");
  }
  return r;
}

}  // namespace bsw
