// The transports of a bearingswarm participant when its QoS profile leaves Fast DDS's built-in
// ones on: the same two, shared memory and UDPv4, except that UDPv4 no longer sends to a reader
// or writer that shared memory already reaches.
//
// Why: Fast DDS 2.9 sends every sample to a same-host peer twice, once over each transport (each
// transport selects its own locators of the peer; nothing removes the UDP ones when a shared-
// memory one is usable). On the 4-agent square at 1 kHz that is 30 000 UDP datagrams a second
// that every receiver then discards as duplicates: the agents used 14.7 s of CPU per 10 s with
// Fast DDS's pair, 7.6 s with these (README, "QoS profiles"; scripts/bench_dds.sh transport).
//
// Peers on other hosts announce no usable shared-memory locator (Fast DDS drops a shared-memory
// locator of another host when it reads the peer's discovery data), so they are reached over UDP
// exactly as before, and so are other vendors' participants on this host (Cyclone DDS announces
// UDP only). A profile that declares its own transports gets exactly those.
//
// The shared-memory port of each participant queues kShmPortQueue messages, not Fast DDS's 512.
// A full port drops what is pushed to it, silently (Fast DDS logs it at info level only), and a
// reliable writer repairs the loss only at its next heartbeat. Before these transports, the UDP
// copy of every sample hid such losses. The 27-agent lattice in lockstep (dds.neighbours_only, 1
// s of flight) fills the monitor's port on a loaded 2-core host: with Fast DDS's 3 s heartbeat
// the repair came so late that the monitor read agents as silent and the run as lost, in 5 runs
// of 8. A 4096-message queue alone: 0 of 4; a 0.5 s heartbeat alone (bsw.lockstep writers,
// bearingswarm_qos.xml): 0 of 4. Both ship: the queue keeps the losses away, the heartbeat
// bounds what one that still happens costs.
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
