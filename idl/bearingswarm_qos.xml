<?xml version="1.0" encoding="UTF-8" ?>
<!--
  QoS profiles of the bearingswarm topics (Fast DDS 2.9 XML). Every process loads this file
  (option qos-file; default: the copy installed in share/bearingswarm beside the executables'
  bin folder) before creating any entity, and creates each DataWriter and DataReader with one of
  these profiles by name. Which topic uses which is the topic registry, idl/dds/topics.cpp
  (docs/dds.md, which tabulates them); the test dds.registry checks that every profile it names is
  here and every profile here is used.

  bsw.lockstep   simulated clock: nothing may be lost, or the lockstep would stall. Reliable,
                 transient-local (a late joiner gets the last samples). Readers keep all: a
                 keep-last reader drops its oldest sample when a burst overfills it, and a
                 stranger's burst on a neighbour's topic (dds.rogue_samples) could then push out
                 the honest sample its agent waits for. Writers keep 4096, so that a reliable
                 reader that falls behind (the monitor) can still be repaired, and send a
                 heartbeat every 0.5 s (Fast DDS's default: 3 s): a lost datagram is repaired
                 only after one, and until then the lockstep waits for it, and the monitor
                 hears nothing more of that agent (it judges an agent silent after 2 s).
  bsw.realtime   real time, high-rate data (state, truth, measurements): best-effort, keep-last 1
                 (only the newest sample matters) and automatic liveliness with a 1 s lease.
                 No DEADLINE policy: Fast DDS re-arms a deadline timer on every write, through its
                 event thread, and under load write() then stalls (BENCHMARKS.md, "Overload").
                 Each agent judges a neighbour's data stale by its step instead (the core's link:
                 scenario key link.max_age_periods).
  bsw.reference  the leaders' references in real time: reliable, transient-local, keep-last 1,
                 so that a leader agent that joins late gets the latest reference at once (no
                 deadline, for the same reason).
  bsw.command    operator commands: reliable, transient-local, keep-last 1 (the newest command
                 stands).
  bsw.summary    the monitor's summary: the same, so that a late subscriber gets the newest.
  bsw.status     agent status, every 0.5 s: best-effort, keep-last 1.
  bsw.monitor    the monitor's readers of every agent's truth: deep histories (it must not miss
                 a logged sample, and it never slows the swarm down).

  Data-sharing is off: it was no faster (BENCHMARKS.md, "Overload"), and a process killed with SIGKILL leaves its
  fast_datasharing_* segments behind, which `fastdds shm clean` does not remove; the SHM
  transport's files it does.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="bsw.participant">
      <rtps>
        <name>bearingswarm</name>
        <builtin>
          <discovery_config>
            <!-- Every participant announces itself once a second (Fast DDS's default: 3 s), so
                 that an agent that starts learns within 1 s of every participant alive, one
                 that claims its id included (bsw_agent waits 1.5 s before it flies). Peers
                 forget a participant 20 s after its last announcement (Fast DDS's default). -->
            <leaseDuration><sec>20</sec></leaseDuration>
            <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <data_writer profile_name="bsw.lockstep">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>4096</depth></historyQos></topic>
      <times><heartbeatPeriod><sec>0</sec><nanosec>500000000</nanosec></heartbeatPeriod></times>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="bsw.lockstep">
      <topic><historyQos><kind>KEEP_ALL</kind></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <data_writer profile_name="bsw.realtime">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration>
          <announcement_period><sec>0</sec><nanosec>250000000</nanosec></announcement_period>
        </liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="bsw.realtime">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration>
        </liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <data_writer profile_name="bsw.reference">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="bsw.reference">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <data_writer profile_name="bsw.command">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_writer>
    <data_reader profile_name="bsw.command">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>

    <data_writer profile_name="bsw.summary">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_writer>
    <data_reader profile_name="bsw.summary">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>

    <data_writer profile_name="bsw.status">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos><reliability><kind>BEST_EFFORT</kind></reliability><data_sharing><kind>OFF</kind></data_sharing></qos>
    </data_writer>
    <data_reader profile_name="bsw.status">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>4</depth></historyQos></topic>
      <qos><reliability><kind>BEST_EFFORT</kind></reliability><data_sharing><kind>OFF</kind></data_sharing></qos>
    </data_reader>

    <data_reader profile_name="bsw.monitor.lockstep">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>4096</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>
    <data_reader profile_name="bsw.monitor.realtime">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos></topic>
      <qos><reliability><kind>BEST_EFFORT</kind></reliability><data_sharing><kind>OFF</kind></data_sharing></qos>
    </data_reader>
  </profiles>
</dds>
