#include "bsw/airframe_record.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <system_error>
#include <vector>

#include "bsw/quaternion.hpp"
#include "bsw/run_folder.hpp"

namespace bsw {

namespace {

constexpr const char* kMagic = "bsw-airframe";
constexpr int kVersion = 1;

void append_vec(std::string& out, const char* key, const double* v, int n) {
  out += ' ';
  out += key;
  out += '=';
  for (int i = 0; i < n; ++i) {
    if (i > 0) out += ',';
    append_number(out, v[i]);
  }
}

/// The n finite numbers of "a,b,c" into v; false when there are not exactly n of them.
bool read_numbers(const std::string& text, double* v, int n) {
  const char* p = text.data();
  const char* end = p + text.size();
  for (int i = 0; i < n; ++i) {
    const auto r = std::from_chars(p, end, v[i]);
    if (r.ec != std::errc() || !std::isfinite(v[i])) return false;
    p = r.ptr;
    if (i + 1 < n) {
      if (p == end || *p != ',') return false;
      ++p;
    }
  }
  return p == end;
}

}  // namespace

std::string format_record(const AirframeRecord& r) {
  std::string out = std::string(kMagic) + ' ' + std::to_string(kVersion) + " id=" + std::to_string(r.id) +
                    " step=" + std::to_string(r.step);
  const double q[4] = {r.x.q_WB.w(), r.x.q_WB.x(), r.x.q_WB.y(), r.x.q_WB.z()};
  append_vec(out, "p", r.x.p_W.data(), 3);
  append_vec(out, "v", r.x.v_W.data(), 3);
  append_vec(out, "q", q, 4);
  append_vec(out, "omega", r.x.omega_B.data(), 3);
  return out;
}

std::optional<AirframeRecord> parse_record(const std::string& line, std::string* error) {
  const auto fail = [&](const std::string& why) -> std::optional<AirframeRecord> {
    if (error) *error = why;
    return std::nullopt;
  };
  std::istringstream in(line);
  std::string magic, field;
  int version = 0;
  if (!(in >> magic >> version) || magic != kMagic) return fail("not an airframe record (it starts 'bsw-airframe 1')");
  if (version != kVersion) return fail("airframe record version " + std::to_string(version) + ", this program reads 1");
  AirframeRecord r;
  double p[3], v[3], q[4], w[3];
  bool got[6] = {};
  while (in >> field) {
    const auto eq = field.find('=');
    if (eq == std::string::npos) return fail("'" + field + "': not key=value");
    const std::string key = field.substr(0, eq), value = field.substr(eq + 1);
    bool ok = !value.empty();
    const char* end = value.data() + value.size();
    if (key == "id") {
      ok = ok && std::from_chars(value.data(), end, r.id).ptr == end;
      got[0] = true;
    } else if (key == "step") {
      ok = ok && std::from_chars(value.data(), end, r.step).ptr == end && r.step >= 0;
      got[1] = true;
    } else if (key == "p") {
      ok = read_numbers(value, p, 3);
      got[2] = true;
    } else if (key == "v") {
      ok = read_numbers(value, v, 3);
      got[3] = true;
    } else if (key == "q") {
      ok = read_numbers(value, q, 4);
      got[4] = true;
    } else if (key == "omega") {
      ok = read_numbers(value, w, 3);
      got[5] = true;
    } else {
      return fail("unknown key '" + key + "'");
    }
    if (!ok) return fail("'" + field + "': not a valid value");
  }
  const char* names[6] = {"id", "step", "p", "v", "q", "omega"};
  for (int i = 0; i < 6; ++i) {
    if (!got[i]) return fail(std::string("missing '") + names[i] + "'");
  }
  r.x.p_W = Vec3(p[0], p[1], p[2]);
  r.x.v_W = Vec3(v[0], v[1], v[2]);
  r.x.q_WB = Quat(q[0], q[1], q[2], q[3]);
  r.x.omega_B = Vec3(w[0], w[1], w[2]);
  if (std::abs(r.x.q_WB.norm() - 1.0) > 1e-6) return fail("q is not a unit quaternion");
  r.x.q_WB.normalize();
  return r;
}

void write_line_file(const std::string& path, const std::string& line, const char* what) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << line << '\n';
    out.flush();
    if (!out) throw std::runtime_error(tmp + ": cannot write the " + what);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) throw std::runtime_error(path + ": cannot replace the " + what);
}

std::optional<std::string> read_line_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::string line;
  std::getline(in, line);
  return line;
}

void write_record_file(const std::string& path, const AirframeRecord& r) {
  write_line_file(path, format_record(r), "airframe record");
}

std::optional<AirframeRecord> read_record_file(const std::string& path, std::string* error) {
  const auto line = read_line_file(path);
  if (!line) {
    if (error) *error = "cannot read it (no such file?)";
    return std::nullopt;
  }
  return parse_record(*line, error);
}

RigidBodyState replacement_state(const RigidBodyState& last) {
  RigidBodyState x;
  x.p_W = last.p_W;
  x.q_WB = heading_of(last.q_WB);
  return x;
}

}  // namespace bsw
