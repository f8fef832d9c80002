// The airframe record: one line of text that keeps an agent's simulated airframe beyond the life
// of its process. In simulation the airframe is the agent process's own state, and a process
// killed in mid-flight would otherwise take its UAV with it; with a record, the process that
// replaces it (bsw_agent --rejoin) flies the same airframe on from where it was last seen.
//
//   bsw-airframe 1 id=3 step=2040 p=x,y,z v=x,y,z q=w,x,y,z omega=x,y,z
//
// World frame (z down) and body frame as everywhere (quaternion.hpp); p [m], v [m/s], q the
// Hamilton quaternion body to world, omega [rad/s] in the body frame; every number the shortest
// text that reads back to the same double. DDS-free.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "bsw/airframe.hpp"

namespace bsw {

struct AirframeRecord {
  int id = 0;              ///< the agent's
  std::int64_t step = 0;   ///< the control step the state is at
  RigidBodyState x;
};

std::string format_record(const AirframeRecord& r);
/// The record of one line, or nothing with `error` saying what is wrong with it.
std::optional<AirframeRecord> parse_record(const std::string& line, std::string* error);

/// Writes one line to `path` atomically (a temporary beside it, then a rename), so that a process
/// killed while writing leaves the previous line whole. Throws std::runtime_error naming `what`.
void write_line_file(const std::string& path, const std::string& line, const char* what);
/// The first line of `path`, or nothing when it cannot be read.
std::optional<std::string> read_line_file(const std::string& path);

/// Writes the record to `path` atomically (write_line_file). Throws std::runtime_error.
void write_record_file(const std::string& path, const AirframeRecord& r);
/// The record in `path`, or nothing with `error` saying why (no file, malformed).
std::optional<AirframeRecord> read_record_file(const std::string& path, std::string* error);

/// The replacement rule (bsw_agent --rejoin): the airframe takes off again where it was last
/// seen, at rest (zero velocity and body rate) and level at its last heading. The state it had
/// when its process died is at most one record period old, and it is not the state it would have
/// after the gap: nothing flew it in between.
RigidBodyState replacement_state(const RigidBodyState& last);

}  // namespace bsw
