# The core: laws, geometry, dynamics, scenarios, simulator. Pure C++17 + Eigen; no DDS header.
add_library(bsw_core
  src/agent_loop.cpp
  src/agent_runtime.cpp
  src/analysis.cpp
  src/airframe.cpp
  src/airframe_record.cpp
  src/bearing.cpp
  src/control.cpp
  src/link.cpp
  src/liveness.cpp
  src/quadrotor.cpp
  src/sample_check.cpp
  src/reference.cpp
  src/run_policy.cpp
  src/run_folder.cpp
  src/scenario.cpp
  src/sensor.cpp
  src/simulator.cpp)
add_library(bearingswarm::core ALIAS bsw_core)
set_target_properties(bsw_core PROPERTIES EXPORT_NAME core OUTPUT_NAME bearingswarm_core
                      POSITION_INDEPENDENT_CODE ON)
target_compile_features(bsw_core PUBLIC cxx_std_17)
target_include_directories(bsw_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
find_package(Threads REQUIRED)
target_link_libraries(bsw_core PUBLIC Eigen3::Eigen Threads::Threads PRIVATE yaml-cpp $<BUILD_INTERFACE:bsw_flags>)

# The process skeleton shared by every executable (logging, scenario loading, signals, real-time
# scheduling): host plumbing, not part of the installed core.
add_library(bsw_process STATIC process/process.cpp)
add_library(bearingswarm::process ALIAS bsw_process)
target_include_directories(bsw_process PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/process/include)
target_link_libraries(bsw_process PUBLIC bsw_core spdlog::spdlog CLI11::CLI11 PRIVATE bsw_flags)

install(TARGETS bsw_core EXPORT bearingswarmTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/bsw DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT bearingswarmTargets NAMESPACE bearingswarm::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/bearingswarm)
include(CMakePackageConfigHelpers)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/bearingswarmConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/bearingswarmConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/bearingswarm)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/bearingswarmConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/bearingswarmConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/bearingswarmConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/bearingswarm)
