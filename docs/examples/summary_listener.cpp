// A third-party subscriber of the monitor's summary (docs/dds.md). Build it against the types that
// fastddsgen generates from idl/bearingswarm.idl (the build puts them in build/idl/gen):
//   g++ -std=c++17 -O2 docs/examples/summary_listener.cpp -Ibuild/idl/gen build/idl/libbsw_idl.a \
//       -lfastrtps -lfastcdr -o /tmp/summary_listener
//   /tmp/summary_listener 7        # the swarm's DDS domain; prints every summary for 60 s
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>

#include "bearingswarmPubSubTypes.h"

using namespace eprosima::fastdds::dds;

struct Print : DataReaderListener {
  void on_subscription_matched(DataReader*, const SubscriptionMatchedStatus& st) override {
    std::printf("summary writers matched: %d\n", st.current_count);
    std::fflush(stdout);
  }
  void on_data_available(DataReader* reader) override {
    bearingswarm::v1::MonitorSummary s;
    SampleInfo info;
    while (reader->take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK) {
      if (info.valid_data) {
        std::printf("step %llu  t %.2f s  agents %u of %u  bearing error %.3g  attitude error %.3g\n",
                    static_cast<unsigned long long>(s.step()), s.stamp_s(), s.agents_alive(), s.agents_expected(),
                    s.max_bearing_error(), s.max_attitude_error());
        std::fflush(stdout);  // line by line, also into a pipe or a file
      }
    }
  }
};

int main(int argc, char** argv) {
  const int domain = argc > 1 ? std::atoi(argv[1]) : 0;
  DomainParticipant* p = DomainParticipantFactory::get_instance()->create_participant(domain, PARTICIPANT_QOS_DEFAULT);
  TypeSupport type(new bearingswarm::v1::MonitorSummaryPubSubType());
  type.register_type(p);  // as bearingswarm::v1::MonitorSummary, the name the swarm uses
  Topic* topic = p->create_topic("bsw/v1/monitor/summary", type.get_type_name(), TOPIC_QOS_DEFAULT);
  DataReaderQos qos = DATAREADER_QOS_DEFAULT;  // bsw.summary: reliable, transient-local, keep-last 1
  qos.reliability().kind = RELIABLE_RELIABILITY_QOS;
  qos.durability().kind = TRANSIENT_LOCAL_DURABILITY_QOS;
  Print print;
  p->create_subscriber(SUBSCRIBER_QOS_DEFAULT)->create_datareader(topic, qos, &print);
  std::this_thread::sleep_for(std::chrono::seconds(60));
  p->delete_contained_entities();
  DomainParticipantFactory::get_instance()->delete_participant(p);
}
