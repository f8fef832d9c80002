find_package(Catch2 2 REQUIRED)
include(Catch)

add_executable(bsw_tests
  main.cpp
  test_quaternion.cpp
  test_bearing.cpp
  test_control.cpp
  test_scenario.cpp
  test_simulation.cpp
  test_reference.cpp)
target_link_libraries(bsw_tests PRIVATE bearingswarm::core Catch2::Catch2 bsw_flags)
target_compile_definitions(bsw_tests PRIVATE BSW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
catch_discover_tests(bsw_tests)

# The core and its Catch2 tests built again with clang (into clang-core/ of this build folder) and
# run there, the golden initial states included. Not registered when this build is clang already.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  find_program(BSW_CLANGXX NAMES clang++ clang++-14)
  add_test(NAME core.clang_build COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/clang_build.sh
           ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/clang-core ${BSW_CLANGXX})
  # It uses both cores for minutes on a first run: alone, and with room on a loaded machine.
  set_tests_properties(core.clang_build PROPERTIES TIMEOUT 1800 RUN_SERIAL TRUE
                       PASS_REGULAR_EXPRESSION "golden initial states pass under clang")
endif()

# The executables' own behaviour: exit codes, error messages, the generator.
add_test(NAME cli.executables COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh
         $<TARGET_FILE:bsw_simulate> $<TARGET_FILE:bsw_generate> ${PROJECT_SOURCE_DIR})
set_tests_properties(cli.executables PROPERTIES TIMEOUT 300)

# The plots and the report of a run folder (scripts/report.py, Debian's /usr/bin/python3).
add_test(NAME report.figures_and_errors COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/report_test.sh
         $<TARGET_FILE:bsw_simulate> ${PROJECT_SOURCE_DIR})
set_tests_properties(report.figures_and_errors PROPERTIES TIMEOUT 300)

# The installed package works for a project that builds on the core.
add_test(NAME package.find_package COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/package_test.sh ${PROJECT_BINARY_DIR})
set_tests_properties(package.find_package PROPERTIES TIMEOUT 300 PASS_REGULAR_EXPRESSION "rank 8 of 8")

# The swarm over DDS: several processes on loopback, each case on its own domain.
if(BSW_WITH_DDS)
  # Another vendor's subscriber (Cyclone DDS from Debian) on the project's IDL.
  find_package(CycloneDDS REQUIRED)
  find_program(BSW_IDLC idlc REQUIRED)
  add_subdirectory(cyclone)
  add_subdirectory(bench)
  set(bsw_dds_domain 101)
  foreach(case lockstep_equals_inprocess realtime_converges signals neighbours_only commands cyclone_subscriber)
    add_test(NAME dds.${case} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/dds_test.sh ${case}
             ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR} ${bsw_dds_domain})
    set_tests_properties(dds.${case} PROPERTIES TIMEOUT 900 RUN_SERIAL TRUE)
    math(EXPR bsw_dds_domain "${bsw_dds_domain} + 1")
  endforeach()
endif()
