add_executable(bsw_simulate simulate.cpp)
target_link_libraries(bsw_simulate PRIVATE bearingswarm::core spdlog::spdlog CLI11::CLI11 bsw_warnings)
install(TARGETS bsw_simulate RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
