add_executable(bsw_agent agent.cpp agent_io.cpp)
target_link_libraries(bsw_agent PRIVATE bearingswarm::dds CLI11::CLI11 bsw_flags)
install(TARGETS bsw_agent RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
