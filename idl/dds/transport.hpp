// The transports of a bearingswarm participant when its QoS profile leaves Fast DDS's built-in
// ones on: the same two, shared memory and UDPv4, except that UDPv4 no longer sends to a reader
// or writer that shared memory already reaches.
//
// Why: Fast DDS 2.9 sends every sample to a same-host peer twice, once over each transport (each
// transport selects its own locators of the peer; nothing removes the UDP ones when a shared-
// memory one is usable), and every receiver then discards the second copy. Sending it once
// halves the agents' CPU on one host (docs/dds.md, "QoS profiles"; BENCHMARKS.md, "The swarm over
// DDS"; scripts/bench_dds.sh transport).
//
// Peers on other hosts announce no usable shared-memory locator (Fast DDS drops a shared-memory
// locator of another host when it reads the peer's discovery data), so they are reached over
// UDP, and so are other vendors' participants on this host (Cyclone DDS announces UDP only). A
// profile that declares its own transports gets exactly those.
//
// The shared-memory port of each participant queues kShmPortQueue messages, not Fast DDS's 512.
// A full port drops what is pushed to it, silently (Fast DDS logs it at info level only), and a
// reliable writer repairs the loss only at its next heartbeat; meanwhile the lockstep waits and
// the monitor may judge the sender silent. Bursts the size of a lockstep lattice's (27 agents,
// dds.neighbours_only) fill a 512-message port on a loaded host. Two things bound this, and both
// ship: the deep queue keeps the losses away, and the bsw.lockstep writers' 0.5 s heartbeat
// (bearingswarm_qos.xml) bounds what a loss that still happens costs (BENCHMARKS.md, "Faults
// measured by the tests", "Transports and buffers").
#pragma once

#include <cstdint>

#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>

namespace bsw::dds {

/// Messages each shared-memory port queues (Fast DDS's default: 512).
constexpr std::uint32_t kShmPortQueue = 4096;

/// When `qos` uses Fast DDS's built-in transports and declares none of its own, replaces them by
/// the same shared-memory transport (first) and a UDPv4 transport that skips every peer endpoint
/// shared memory has selected, configured as the built-in ones would be. Returns whether it did.
bool use_shm_first_transports(eprosima::fastdds::dds::DomainParticipantQos& qos);

}  // namespace bsw::dds
