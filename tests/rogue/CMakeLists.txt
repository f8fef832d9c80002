# A stranger that publishes malformed samples into a running swarm, for dds.rogue_samples
# (tests/py/test_dds.py, TestRogueSamples).
add_executable(bsw_rogue rogue.cpp)
target_link_libraries(bsw_rogue PRIVATE bearingswarm::dds CLI11::CLI11 bsw_flags)
