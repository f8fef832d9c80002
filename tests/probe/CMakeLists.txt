# A plain Fast DDS participant, as a third-party tool creates one, for the test
# dds.third_party_participant and dds.discovery_server (tests/py/test_typeobject.py).
add_executable(bsw_probe_participant probe.cpp)
target_link_libraries(bsw_probe_participant PRIVATE bearingswarm::idl bearingswarm::dds CLI11::CLI11 bsw_flags)
