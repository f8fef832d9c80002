add_executable(bsw_monitor monitor.cpp)
target_link_libraries(bsw_monitor PRIVATE bearingswarm::dds CLI11::CLI11 bsw_flags)
install(TARGETS bsw_monitor RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
