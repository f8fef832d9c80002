// bsw_pingpong: a raw Fast DDS ping-pong, for comparison with the swarm's own message latency.
// One process echoes (--pong); the other (--ping) sends AgentState samples, waits for each echo
// and prints the one-way latency (round trip / 2), p50 and p99. Same QoS profile as the swarm's
// real-time topics (bsw.realtime), same type, same transports.
#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "bsw/process.hpp"
#include "dds/node.hpp"
#include "dds/participant.hpp"

namespace v1 = bearingswarm::v1;
using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
  bool ping = false, pong = false;
  int domain = 0, count = 20000;
  double period_us = 1000.0, timeout_s = 60.0;
  using bsw::dds::Topic;
  std::string profile = bsw::dds::profile(Topic::state, bsw::dds::Timing::realtime, bsw::dds::Endpoint::writer);
  std::string qos_file = BSW_BUILD_QOS_FILE;
  CLI::App app{"Raw Fast DDS ping-pong on the swarm's type and QoS: one-way latency p50/p99."};
  app.add_flag("--ping", ping, "Send pings and measure");
  app.add_flag("--pong", pong, "Echo pings");
  app.add_option("--domain", domain, "DDS domain id");
  app.add_option("--count", count, "Pings to send");
  app.add_option("--period-us", period_us, "Time between pings [us]");
  app.add_option("--profile", profile, "QoS profile of both topics")->capture_default_str();
  app.add_option("--qos-file", qos_file, "QoS profile file")->check(CLI::ExistingFile)->capture_default_str();
  app.add_option("--timeout", timeout_s, "Give up after [s]");
  std::string secure;
  bsw::dds::add_secure_option(app, secure, "agent 1's (--ping) or agent 2's (--pong)");
  BSW_CLI_PARSE(app, argc, argv);
  if (ping == pong) {
    std::fprintf(stderr, "give exactly one of --ping or --pong\n");
    return 2;
  }
  bsw::install_shutdown_handlers();
  bsw::dds::ParticipantOptions po;
  po.domain = domain, po.qos_file = qos_file, po.name = ping ? "bsw_ping" : "bsw_pong";
  // Secured, the ping holds agent 1's identity and the pong agent 2's (neighbours in the square),
  // and each writes its own state topic: what their permissions grant.
  if (!secure.empty()) po.security = {secure, bsw::dds::agent_identity(ping ? 1 : 2)};
  const std::string ping_topic = secure.empty() ? "bsw/bench/ping" : bsw::dds::topic_name(Topic::state, 1);
  const std::string pong_topic = secure.empty() ? "bsw/bench/pong" : bsw::dds::topic_name(Topic::state, 2);
  bsw::dds::Participant p(po);
  std::mutex m;
  std::condition_variable cv;
  std::uint64_t echoed = 0;
  auto out = p.writer_named<Topic::state>(ping ? ping_topic : pong_topic, profile.c_str());
  v1::AgentState echo;
  auto in = p.reader_named<Topic::state>(ping ? pong_topic : ping_topic, profile.c_str(),
                                     [&](const bsw::dds::Reader<v1::AgentState>& r) {
                                       r.take_each([&](const v1::AgentState& s) {
                                         if (pong) {
                                           echo = s;
                                           out.write(echo);
                                         } else {
                                           std::lock_guard<std::mutex> lock(m);
                                           echoed = std::max<std::uint64_t>(echoed, s.step());
                                           cv.notify_all();
                                         }
                                       });
                                     });
  const auto t0 = Clock::now();
  while (!bsw::shutdown_requested() && (in.matched() == 0 || out.matched() == 0)) {
    if (Clock::now() - t0 > std::chrono::duration<double>(timeout_s)) return 1;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (pong) {
    while (!bsw::shutdown_requested() && Clock::now() - t0 < std::chrono::duration<double>(timeout_s)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return 0;
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  std::vector<double> one_way_us;
  v1::AgentState s;
  int lost = 0;
  for (int k = 1; k <= count && !bsw::shutdown_requested(); ++k) {
    s.step(static_cast<std::uint64_t>(k));
    const auto sent = Clock::now();
    out.write(s);
    std::unique_lock<std::mutex> lock(m);
    if (cv.wait_for(lock, std::chrono::milliseconds(100), [&] { return echoed >= static_cast<std::uint64_t>(k); })) {
      one_way_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - sent).count() / 2.0);
    } else {
      ++lost;
    }
    lock.unlock();
    std::this_thread::sleep_until(sent + std::chrono::duration<double, std::micro>(period_us));
  }
  std::sort(one_way_us.begin(), one_way_us.end());
  const auto q = [&](double x) { return one_way_us.empty() ? 0.0 : one_way_us[static_cast<size_t>(x * (one_way_us.size() - 1))]; };
  std::printf("raw ping-pong one-way p50 %.1f us p99 %.1f us (%zu echoes, %d lost)\n", q(0.5), q(0.99), one_way_us.size(), lost);
  return 0;
}
