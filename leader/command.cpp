// bsw_command: sends an operator command (hold, resume, land) to the whole swarm.
#include <chrono>
#include <cstdio>
#include <thread>

#include <CLI/CLI.hpp>

#include "dds/convert.hpp"
#include "dds/node.hpp"

namespace {

namespace v1 = bearingswarm::v1;
using Clock = std::chrono::steady_clock;

struct Options {
  std::string kind;
  int domain = 0;
  std::uint64_t at_step = 0;
  std::uint32_t seq = 0;
  double wait_s = 5.0;
  int readers = 1;
  double linger_s = 0.0;
  std::string qos_file = bsw::dds::default_qos_file();
  std::string secure;
};

void add_options(CLI::App& app, Options& o) {
  app.add_option("command", o.kind, "hold, resume or land")->required()->check(CLI::IsMember({"hold", "resume", "land"}));
  app.add_option("--domain", o.domain, "DDS domain id")->check(CLI::Range(0, bsw::dds::PortRule::kMaxDomain))->capture_default_str();
  app.add_option("--at-step", o.at_step, "Control step at which it applies (simulated clock: makes the run deterministic); default: at once");
  app.add_option("--seq", o.seq, "Sequence number (default: milliseconds since the epoch, so that a newer command wins)");
  app.add_option("--wait", o.wait_s, "How long to wait for the swarm's readers to match and acknowledge [s]")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--readers", o.readers, "Wait until this many readers (agents and the leader process) have matched")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--linger", o.linger_s,
                 "Stay this long after sending [s], so that readers that match later (a replacement agent) get the "
                 "command too; Ctrl-C ends it early. Whether it lives changes nothing for the readers that have it")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  bsw::dds::add_qos_option(app, o.qos_file);
  bsw::dds::add_secure_option(app, o.secure, "the operator");
}

v1::SwarmCommand command_of(const Options& o) {
  v1::SwarmCommand c;
  c.sequence_number(o.seq != 0 ? o.seq
                               : static_cast<std::uint32_t>(std::chrono::duration_cast<std::chrono::milliseconds>(
                                                                std::chrono::system_clock::now().time_since_epoch())
                                                                .count() %
                                                            4000000000ULL));
  c.kind(bsw::dds::to_idl(o.kind == "hold"     ? bsw::OperatorCommand::hold
                          : o.kind == "resume" ? bsw::OperatorCommand::resume
                                               : bsw::OperatorCommand::land));
  c.effective_step(o.at_step);
  return c;
}

/// Sends the command and stays --linger; the exit status.
int send(const Options& o) {
  // Not the first free participant id: after a bsw_command killed with SIGKILL, the next one
  // would take the dead one's, and some of the swarm's participants never matched it
  // (dds.commands): ids 80-99, the first whose shared-memory ports nobody left behind.
  bsw::dds::ParticipantOptions po;
  po.domain = o.domain, po.qos_file = o.qos_file, po.name = "bsw_command";
  po.participant_id = bsw::dds::unpinned_participant_id(o.domain, 80, 99);
  if (!o.secure.empty()) po.security = {o.secure, bsw::dds::kOperatorIdentity};
  bsw::dds::Participant p(po);
  auto w = p.writer<bsw::dds::Topic::command>(bsw::dds::kSwarmWide);
  const v1::SwarmCommand c = command_of(o);
  // Give discovery a moment, then publish; transient-local durability delivers it to readers
  // that match later too, for as long as this process lives.
  const auto t0 = Clock::now();
  while (w.matched() < o.readers && Clock::now() - t0 < std::chrono::duration<double>(o.wait_s)) {
    if (bsw::shutdown_requested()) return 130;  // nothing sent
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  // Readers still discovering this writer's participant get the sample through transient-local
  // durability, as long as this process lives: stay a moment.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  if (!w.write(c)) {
    // Nothing was sent: no reader can have it, whatever matched.
    std::fprintf(stderr, "error: bsw_command: the %s command could not be written (the DDS writer refused it)\n", o.kind.c_str());
    return bsw::kExitRuntimeError;
  }
  const bool acked = w.flush(o.wait_s);
  std::printf("%s sent (seq %u, step %llu) to %d readers%s\n", o.kind.c_str(), c.sequence_number(),
              static_cast<unsigned long long>(o.at_step), w.matched(), acked ? "" : " (not all acknowledged)");
  if (w.matched() < o.readers) std::fprintf(stderr, "warning: only %d of %d readers matched\n", w.matched(), o.readers);
  std::fflush(stdout);
  const int rc = w.matched() >= o.readers ? 0 : 1;
  const auto t_sent = Clock::now();
  while (!bsw::shutdown_requested() && Clock::now() - t_sent < std::chrono::duration<double>(o.linger_s)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return bsw::shutdown_requested() ? 130 : rc;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  CLI::App app{"Sends an operator command to the swarm: hold (keep formation, stop translating), resume (continue the schedule) or land (come to rest and stop)."};
  add_options(app, o);
  BSW_CLI_PARSE(app, argc, argv);
  if (!bsw::dds::check_qos_file(o.qos_file)) return bsw::kExitRefused;
  bsw::install_shutdown_handlers();
  try {
    return send(o);
  } catch (const bsw::RefusedInput& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return bsw::kExitRefused;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return bsw::kExitRuntimeError;
  }
}
