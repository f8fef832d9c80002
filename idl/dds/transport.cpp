#include "dds/transport.hpp"

#include <algorithm>
#include <memory>
#include <vector>

#include <fastdds/rtps/common/LocatorSelector.hpp>
#include <fastdds/rtps/transport/ChainingTransport.h>
#include <fastdds/rtps/transport/ChainingTransportDescriptor.h>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>

namespace bsw::dds {

namespace {

namespace rtps = eprosima::fastrtps::rtps;
namespace fdds = eprosima::fastdds::rtps;

/// Fast DDS's UDPv4 transport, except in locator selection: an endpoint for which a transport
/// registered before it (shared memory) has already selected a locator is not selected again.
class ShmFirstUdpTransport : public fdds::ChainingTransport {
 public:
  explicit ShmFirstUdpTransport(const fdds::ChainingTransportDescriptor& d) : ChainingTransport(d) {}

  void select_locators(rtps::LocatorSelector& selector) const override {
    // Every transport's selection starts from LocatorSelector::transport_starts(), which marks
    // each *enabled* entry for processing; the entries served over shared memory are disabled
    // for the UDP pass only, then enabled again. Selection runs under the endpoint's lock.
    auto& entries = selector.transport_starts();
    std::vector<rtps::LocatorSelectorEntry*> served;
    for (rtps::LocatorSelectorEntry* e : entries) {
      const bool by_shm = std::any_of(e->state.unicast.begin(), e->state.unicast.end(),
                                      [e](size_t j) { return e->unicast[j].kind == LOCATOR_KIND_SHM; });
      if (e->enabled && by_shm) {
        e->enabled = false;
        served.push_back(e);
      }
    }
    low_level_transport_->select_locators(selector);
    for (rtps::LocatorSelectorEntry* e : served) e->enabled = true;
  }

  fdds::TransportDescriptorInterface* get_configuration() override { return low_level_transport_->get_configuration(); }

  bool send(rtps::SenderResource* low, const rtps::octet* buffer, uint32_t size, rtps::LocatorsIterator* begin,
            rtps::LocatorsIterator* end, const std::chrono::steady_clock::time_point& timeout) override {
    return low->send(buffer, size, begin, end, timeout);
  }

  void receive(fdds::TransportReceiverInterface* next, const rtps::octet* buffer, uint32_t size,
               const rtps::Locator_t& local, const rtps::Locator_t& remote) override {
    next->OnDataReceived(buffer, size, local, remote);
  }
};

struct ShmFirstUdpDescriptor : fdds::ChainingTransportDescriptor {
  explicit ShmFirstUdpDescriptor(std::shared_ptr<fdds::UDPv4TransportDescriptor> udp)
      : ChainingTransportDescriptor(std::move(udp)) {}
  fdds::TransportInterface* create_transport() const override { return new ShmFirstUdpTransport(*this); }
};

}  // namespace

bool use_shm_first_transports(eprosima::fastdds::dds::DomainParticipantQos& qos) {
  auto& t = qos.transport();
  if (!t.use_builtin_transports || !t.user_transports.empty()) return false;
  // As RTPSParticipantImpl configures the built-in pair (Fast DDS 2.9): the socket buffer sizes
  // of the profile, and a segment twice the larger of them (0: the 512 KiB default).
  auto udp = std::make_shared<fdds::UDPv4TransportDescriptor>();
  udp->sendBufferSize = t.send_socket_buffer_size;
  udp->receiveBufferSize = t.listen_socket_buffer_size;
  auto shm = std::make_shared<fdds::SharedMemTransportDescriptor>();
  shm->segment_size(std::max(t.send_socket_buffer_size, t.listen_socket_buffer_size) * 2);
  shm->max_message_size(udp->max_message_size());
  shm->port_queue_capacity(kShmPortQueue);
  t.use_builtin_transports = false;
  t.user_transports.push_back(shm);  // registered first: selects before UDP does
  t.user_transports.push_back(std::make_shared<ShmFirstUdpDescriptor>(udp));
  return true;
}

}  // namespace bsw::dds
