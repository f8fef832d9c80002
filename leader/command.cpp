// bsw_command: sends an operator command (hold, resume, land) to the whole swarm.
#include <chrono>
#include <cstdio>
#include <thread>

#include <CLI/CLI.hpp>

#include "dds/convert.hpp"
#include "dds/node.hpp"

int main(int argc, char** argv) {
  std::string kind;
  int domain = 0;
  std::uint64_t at_step = 0;
  std::uint32_t seq = 0;
  double wait_s = 5.0;
  int readers = 1;
  double linger_s = 0.0;
  std::string qos_file = bsw::dds::default_qos_file();
  CLI::App app{"Sends an operator command to the swarm: hold (keep formation, stop translating), resume (continue the schedule) or land (come to rest and stop)."};
  app.add_option("command", kind, "hold, resume or land")->required()->check(CLI::IsMember({"hold", "resume", "land"}));
  app.add_option("--domain", domain, "DDS domain id")->check(CLI::Range(0, bsw::dds::PortRule::kMaxDomain))->capture_default_str();
  app.add_option("--at-step", at_step, "Control step at which it applies (simulated clock: makes the run deterministic); default: at once");
  app.add_option("--seq", seq, "Sequence number (default: milliseconds since the epoch, so that a newer command wins)");
  app.add_option("--wait", wait_s, "How long to wait for the swarm's readers to match and acknowledge [s]")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--readers", readers, "Wait until this many readers (agents and the leader process) have matched")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--linger", linger_s,
                 "Stay this long after sending [s], so that readers that match later (a replacement agent) get the "
                 "command too; Ctrl-C ends it early. Whether it lives changes nothing for the readers that have it")
      ->check(CLI::NonNegativeNumber);
  bsw::dds::add_qos_option(app, qos_file);
  std::string secure;
  bsw::dds::add_secure_option(app, secure, "the operator");
  BSW_CLI_PARSE(app, argc, argv);
  if (!bsw::dds::check_qos_file(qos_file)) return bsw::kExitRefused;
  bsw::install_shutdown_handlers();
  namespace v1 = bearingswarm::v1;
  try {
    // Not the first free participant id: after a bsw_command killed with SIGKILL, the next one
    // would take the dead one's, and some of the swarm's participants never matched it
    // (dds.commands): ids 80-99, the first whose shared-memory ports nobody left behind.
    bsw::dds::ParticipantOptions po;
    po.domain = domain, po.qos_file = qos_file, po.name = "bsw_command";
    po.participant_id = bsw::dds::unpinned_participant_id(domain, 80, 99);
    if (!secure.empty()) po.security = {secure, bsw::dds::kOperatorIdentity};
    bsw::dds::Participant p(po);
    auto w = p.writer<bsw::dds::Topic::command>(bsw::dds::kSwarmWide);
    v1::SwarmCommand c;
    if (seq == 0) {
      seq = static_cast<std::uint32_t>(std::chrono::duration_cast<std::chrono::milliseconds>(
                                           std::chrono::system_clock::now().time_since_epoch()).count() % 4000000000ULL);
    }
    c.sequence_number(seq);
    c.kind(bsw::dds::to_idl(kind == "hold" ? bsw::OperatorCommand::hold
                            : kind == "resume" ? bsw::OperatorCommand::resume : bsw::OperatorCommand::land));
    c.effective_step(at_step);
    // Give discovery a moment, then publish; transient-local durability delivers it to readers
    // that match later too, for as long as this process lives.
    const auto t0 = std::chrono::steady_clock::now();
    while (w.matched() < readers && std::chrono::steady_clock::now() - t0 < std::chrono::duration<double>(wait_s)) {
      if (bsw::shutdown_requested()) return 130;  // nothing sent
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    // Readers still discovering this writer's participant get the sample through transient-local
    // durability, as long as this process lives: stay a moment.
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    if (!w.write(c)) {
      // Nothing was sent: no reader can have it, whatever matched.
      std::fprintf(stderr, "error: bsw_command: the %s command could not be written (the DDS writer refused it)\n", kind.c_str());
      return bsw::kExitRuntimeError;
    }
    const bool acked = w.flush(wait_s);
    std::printf("%s sent (seq %u, step %llu) to %d readers%s\n", kind.c_str(), seq, static_cast<unsigned long long>(at_step),
                w.matched(), acked ? "" : " (not all acknowledged)");
    if (w.matched() < readers) std::fprintf(stderr, "warning: only %d of %d readers matched\n", w.matched(), readers);
    std::fflush(stdout);
    const int rc = w.matched() >= readers ? 0 : 1;
    const auto t_sent = std::chrono::steady_clock::now();
    while (!bsw::shutdown_requested() && std::chrono::steady_clock::now() - t_sent < std::chrono::duration<double>(linger_s)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return bsw::shutdown_requested() ? 130 : rc;
  } catch (const bsw::RefusedInput& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return bsw::kExitRefused;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return bsw::kExitRuntimeError;
  }
}
