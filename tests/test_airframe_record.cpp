// The airframe record (airframe_record.hpp): what keeps a simulated airframe beyond its process;
// and the schedule record (reference.hpp): what keeps the leader process's schedule beyond it.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>

#include "bsw/agent_runtime.hpp"
#include "bsw/airframe_record.hpp"
#include "bsw/quaternion.hpp"
#include "bsw/reference.hpp"
#include "bsw/scenario.hpp"

using namespace bsw;

TEST_CASE("Airframe record: every number reads back exactly and malformed lines are refused with the reason", "[record]") {
  AirframeRecord r;
  r.id = 3;
  r.step = 123456789012LL;
  r.x.p_W = Vec3(0.1, -2.0 / 3.0, 1e-300);
  r.x.v_W = Vec3(std::nextafter(1.0, 2.0), -0.0, 5e-324);
  r.x.q_WB = Quat(Eigen::AngleAxisd(0.7, Vec3(0.3, -0.4, 0.5).normalized()));
  r.x.omega_B = Vec3(1.0 / 7.0, 2.0, -3.5);
  const std::string line = format_record(r);
  std::string why;
  const auto back = parse_record(line, &why);
  REQUIRE(back.has_value());
  CHECK(back->id == 3);
  CHECK(back->step == r.step);
  CHECK(back->x.p_W == r.x.p_W);
  CHECK(back->x.v_W == r.x.v_W);
  CHECK(back->x.omega_B == r.x.omega_B);
  CHECK(back->x.q_WB.coeffs() == r.x.q_WB.normalized().coeffs());
  const std::pair<std::string, std::string> bad[] = {
      {"", "not an airframe record"},
      {"bsw-airframe 2 id=3", "version 2"},
      {"bsw-airframe 1 id=3 step=1 p=0,0,0 v=0,0,0 q=1,0,0,0", "missing 'omega'"},
      {"bsw-airframe 1 id=3 step=1 p=0,0 v=0,0,0 q=1,0,0,0 omega=0,0,0", "'p=0,0'"},
      {"bsw-airframe 1 id=3 step=1 p=0,nan,0 v=0,0,0 q=1,0,0,0 omega=0,0,0", "'p=0,nan,0'"},
      {"bsw-airframe 1 id=3 step=-1 p=0,0,0 v=0,0,0 q=1,0,0,0 omega=0,0,0", "'step=-1'"},
      {"bsw-airframe 1 id=3 step=1 p=0,0,0 v=0,0,0 q=2,0,0,0 omega=0,0,0", "not a unit quaternion"},
      {"bsw-airframe 1 id=3 step=1 p=0,0,0 v=0,0,0 q=1,0,0,0 omega=0,0,0 mass=1", "unknown key 'mass'"},
  };
  for (const auto& [text, reason] : bad) {
    INFO(text);
    why.clear();
    CHECK_FALSE(parse_record(text, &why).has_value());
    CHECK(why.find(reason) != std::string::npos);
  }
}

TEST_CASE("Airframe record: the file is replaced whole and the replacement takes off at rest and level at its heading", "[record]") {
  const auto dir = std::filesystem::temp_directory_path() / ("bsw_record_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "agent_3.airframe").string();
  AirframeRecord r;
  r.id = 3;
  r.step = 10;
  r.x.p_W = Vec3(1, 2, -3);
  r.x.v_W = Vec3(1, 0, 0);
  r.x.q_WB = Quat(Eigen::AngleAxisd(0.4, Vec3::UnitZ())) * Quat(Eigen::AngleAxisd(0.2, Vec3::UnitX()));
  r.x.omega_B = Vec3(0, 0, 0.3);
  write_record_file(path, r);
  r.step = 20;
  write_record_file(path, r);
  std::string why;
  const auto back = read_record_file(path, &why);
  REQUIRE(back.has_value());
  CHECK(back->step == 20);
  CHECK_FALSE(std::filesystem::exists(path + ".tmp"));
  CHECK_FALSE(read_record_file((dir / "none").string(), &why).has_value());
  CHECK(why.find("cannot read") != std::string::npos);
  const RigidBodyState x = replacement_state(back->x);
  CHECK(x.p_W == r.x.p_W);
  CHECK(x.v_W == Vec3::Zero());
  CHECK(x.omega_B == Vec3::Zero());
  CHECK(heading_of(x.q_WB).angularDistance(Quat(Eigen::AngleAxisd(0.4, Vec3::UnitZ()))) < 1e-12);
  CHECK((x.q_WB.toRotationMatrix() * Vec3::UnitZ() - Vec3::UnitZ()).norm() < 1e-12);  // level
  std::filesystem::remove_all(dir);
}

TEST_CASE("Schedule record: where the leader process's schedule is reads back exactly and malformed lines are refused", "[record]") {
  const ScheduleRecord r{123456789012LL, 98765, true, false, 4294967295u};
  std::string why;
  const auto back = parse_schedule_record(format_schedule_record(r), &why);
  REQUIRE(back.has_value());
  CHECK(back->step == r.step);
  CHECK(back->schedule_step == r.schedule_step);
  CHECK(back->held);
  CHECK_FALSE(back->landed);
  CHECK(back->command_seq == 4294967295u);
  CHECK(format_schedule_record(r) == "bsw-schedule 2 step=123456789012 schedule_step=98765 held=1 landed=0 command_seq=4294967295");
  const std::pair<std::string, std::string> bad[] = {
      {"", "not a schedule record"},
      {"bsw-schedule 1 step=1 schedule_step=1 held=0 landed=0", "version 1"},
      {"bsw-schedule 2 step=1 schedule_step=1 held=0 landed=0", "missing 'command_seq'"},
      {"bsw-schedule 2 step=-1 schedule_step=1 held=0 landed=0 command_seq=0", "'step=-1'"},
      {"bsw-schedule 2 step=1 schedule_step=1 held=2 landed=0 command_seq=0", "'held=2'"},
      {"bsw-schedule 2 step=1 schedule_step=x held=0 landed=0 command_seq=0", "'schedule_step=x'"},
      {"bsw-schedule 2 step=1 schedule_step=1 held=0 landed=0 command_seq=4294967296", "beyond a 32-bit"},
      {"bsw-schedule 2 step=1 schedule_step=1 held=0 landed=0 command_seq=0 speed=3", "unknown key 'speed'"},
  };
  for (const auto& [line, reason] : bad) {
    INFO(line);
    std::string e;
    CHECK_FALSE(parse_schedule_record(line, &e).has_value());
    CHECK(e.find(reason) != std::string::npos);
  }
}

TEST_CASE("ReferenceGenerator: the schedule step stops while held and a restart from a record continues it", "[record][reference]") {
  const Scenario s = load_scenario(std::string(BSW_SOURCE_DIR) + "/scenarios/square.yaml");
  const double hz = s.rates.control_hz;
  ReferenceGenerator gen(s.schedule, hz);
  gen.command({OperatorCommand::hold, 100});
  gen.command({OperatorCommand::resume, 200});
  for (std::int64_t k = 0; k < 300; ++k) gen.next(k);
  // 100 ticks before the hold, 100 held, 100 after it.
  CHECK(gen.schedule_step() == 200);
  CHECK_FALSE(gen.held());
  // A generator started from that record, held at once, evaluates the same schedule tick as long
  // as it is held, and goes on from it when resumed.
  ReferenceGenerator again(s.schedule, hz, gen.schedule_step());
  again.command({OperatorCommand::hold, 5000});
  const auto first = again.next(5000);
  CHECK(first.held);
  CHECK(first.schedule_t == 0.2);
  again.command({OperatorCommand::resume, 5010});
  for (std::int64_t k = 5001; k < 5010; ++k) CHECK(again.next(k).schedule_t == 0.2);
  CHECK(again.next(5010).schedule_t == 0.2);
  CHECK(again.next(5011).schedule_t == 0.201);
}

TEST_CASE("restart_schedule_step: the held tick is where the decelerated references came to rest", "[record][reference]") {
  const Scenario s = load_scenario(std::string(BSW_SOURCE_DIR) + "/scenarios/square.yaml");
  const double hz = s.rates.control_hz;
  const Vec3 r_F = leader_offset_F(s, 0);
  // 10 s into the acquisition leg (0.5 m/s along x, no manoeuvre until 40 s).
  const ScheduleRecord r{10000, 10000, false, false};
  const std::int64_t held_at = restart_schedule_step(r, hz);
  CHECK(held_at == 10000 + 1000);
  const LeaderReference last = ReferenceGenerator(s.schedule, hz, r.schedule_step).next(0).leader(r_F);
  const LeaderReference rest = decelerated(last, 60.0);
  ReferenceGenerator again(s.schedule, hz, held_at);
  again.command({OperatorCommand::hold, 0});
  const LeaderReference hold = again.next(0).leader(r_F);
  INFO("rest " << rest.p_W.transpose() << ", hold " << hold.p_W.transpose());
  CHECK((rest.p_W - hold.p_W).norm() < 1e-9);
  CHECK((last.p_W - hold.p_W).norm() == Approx(0.5 * kReferenceRest_s));
  CHECK(hold.v_W.norm() == 0.0);
  // A record that was held (or landed) had stopped already: the same tick.
  CHECK(restart_schedule_step({10000, 7000, true, false}, hz) == 7000);
  CHECK(restart_schedule_step({10000, 7000, true, true}, hz) == 7000);
}

TEST_CASE("AgentRuntime::take_off_again: at rest and level where it is with its heading and nothing held", "[record][runtime]") {
  // A follower of the square flown alone for 2 s from its seeded start (its neighbours' data never
  // arrive: it coasts, then holds), then taken off again, as a process that was stopped rejoins.
  const Scenario s = load_scenario(std::string(BSW_SOURCE_DIR) + "/scenarios/square.yaml");
  const int i = s.index_of(3);
  RigidBodyState start = initial_states(s)[static_cast<size_t>(i)];
  start.v_W = Vec3(0.3, -0.2, 0.1);
  start.omega_B = Vec3(0.0, 0.0, 0.2);
  AgentRuntime rt(s, i, start);
  for (std::int64_t k = 0; k < 2000; ++k) rt.step(k, nullptr);
  const RigidBodyState before = rt.truth();
  REQUIRE(before.v_W.norm() > 1e-3);
  rt.take_off_again();
  const RigidBodyState& x = rt.truth();
  CHECK(x.p_W == before.p_W);
  CHECK(x.v_W == Vec3::Zero());
  CHECK(x.omega_B == Vec3::Zero());
  CHECK((x.q_WB.toRotationMatrix() * Vec3::UnitZ() - Vec3::UnitZ()).norm() < 1e-12);  // level
  CHECK(std::abs(heading_of(x.q_WB).angularDistance(heading_of(before.q_WB))) < 1e-12);
  CHECK(rt.airframe().achieved_accel_W() == Vec3::Zero());  // nothing held from before
  CHECK(rt.broadcast().accel_B == Vec3::Zero());
  // It flies on from there: with no neighbour data the step holds, and nothing diverges.
  for (std::int64_t k = 2000; k < 2100; ++k) rt.step(k, nullptr);
  CHECK(rt.truth().p_W.allFinite());
  CHECK((rt.truth().p_W - before.p_W).norm() < 0.05);
}
