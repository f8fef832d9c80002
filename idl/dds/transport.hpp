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
#pragma once

#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>

namespace bsw::dds {

/// When `qos` uses Fast DDS's built-in transports and declares none of its own, replaces them by
/// the same shared-memory transport (first) and a UDPv4 transport that skips every peer endpoint
/// shared memory has selected, configured as the built-in ones would be. Returns whether it did.
bool use_shm_first_transports(eprosima::fastdds::dds::DomainParticipantQos& qos);

}  // namespace bsw::dds
