# The core, in layers a user links as far as they need (all pure C++17, no DDS header):
#   bearingswarm::laws       the laws, geometry, airframes, links, sensors and the agent's loop;
#                            Eigen only: what a flight computer needs
#   bearingswarm::scenario   the YAML scenario loader and its structural analysis (yaml-cpp)
#   bearingswarm::runfolder  the run policy (who is alive, how a run ends) and the run folder
#   bearingswarm::sim        the in-process simulator
#   bearingswarm::core       all of them
find_package(Threads REQUIRED)

function(bsw_core_layer target export_name)
  add_library(${target} ${ARGN})
  add_library(bearingswarm::${export_name} ALIAS ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${export_name} OUTPUT_NAME bearingswarm_${export_name}
                        POSITION_INDEPENDENT_CODE ON)
  target_compile_features(${target} PUBLIC cxx_std_17)
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(${target} PRIVATE $<BUILD_INTERFACE:bsw_flags>)
endfunction()

bsw_core_layer(bsw_laws laws
  src/agent_loop.cpp
  src/agent_runtime.cpp
  src/airframe.cpp
  src/bearing.cpp
  src/control.cpp
  src/link.cpp
  src/liveness.cpp
  src/quadrotor.cpp
  src/reference.cpp
  src/sample_check.cpp
  src/scenario_model.cpp
  src/sensor.cpp)
target_link_libraries(bsw_laws PUBLIC Eigen3::Eigen)

bsw_core_layer(bsw_scenario scenario src/analysis.cpp src/scenario.cpp)
target_link_libraries(bsw_scenario PUBLIC bsw_laws PRIVATE yaml-cpp)

bsw_core_layer(bsw_runfolder runfolder src/airframe_record.cpp src/run_folder.cpp src/run_policy.cpp)
target_link_libraries(bsw_runfolder PUBLIC bsw_laws Threads::Threads)

bsw_core_layer(bsw_sim sim src/simulator.cpp)
target_link_libraries(bsw_sim PUBLIC bsw_runfolder bsw_scenario)

add_library(bsw_core INTERFACE)
add_library(bearingswarm::core ALIAS bsw_core)
set_target_properties(bsw_core PROPERTIES EXPORT_NAME core)
target_link_libraries(bsw_core INTERFACE bsw_laws bsw_scenario bsw_runfolder bsw_sim)
# The process skeleton shared by every executable (logging, scenario loading, signals, real-time
# scheduling): host plumbing, not part of the installed core.
add_library(bsw_process STATIC process/process.cpp)
add_library(bearingswarm::process ALIAS bsw_process)
target_include_directories(bsw_process PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/process/include)
target_link_libraries(bsw_process PUBLIC bsw_core spdlog::spdlog CLI11::CLI11 PRIVATE bsw_flags)

install(TARGETS bsw_laws bsw_scenario bsw_runfolder bsw_sim bsw_core EXPORT bearingswarmTargets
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
