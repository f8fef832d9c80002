find_package(Catch2 2 REQUIRED)
include(Catch)

add_executable(bsw_tests
  main.cpp
  test_agent_loop.cpp
  test_airframe_record.cpp
  test_analysis.cpp
  test_quadrotor.cpp
  test_quaternion.cpp
  test_bearing.cpp
  test_control.cpp
  test_run_policy.cpp
  test_link_faults.cpp
  test_sample_check.cpp
  test_scenario.cpp
  test_sensor.cpp
  test_simulation.cpp
  test_reference.cpp)
target_link_libraries(bsw_tests PRIVATE bearingswarm::core Catch2::Catch2 bsw_flags)
target_compile_definitions(bsw_tests PRIVATE BSW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Registered as core.NAME (ctest -R core.); in the quick tier (scripts/test.sh --quick: ctest -L quick).
# Name a TEST_CASE without commas and semicolons: Catch2 reads a comma in a name given on its
# command line as "or" (ctest -R and bsw_tests "NAME" then need escapes), and discovery splits a
# name at ";" into two CTest entries that match no case. -w NoTests: an entry that runs no case
# fails (Catch2 exits 0 there otherwise, and CTest said "Passed").
catch_discover_tests(bsw_tests TEST_PREFIX "core." EXTRA_ARGS -w NoTests PROPERTIES LABELS quick)

# The core and its Catch2 tests built again with clang (into clang-core/ of this build folder) and
# run there, the golden initial states included. Not registered when this build is clang already.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  find_program(BSW_CLANGXX NAMES clang++ clang++-14)
  add_test(NAME core.clang_build COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/clang_build.sh
           ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/clang-core ${BSW_CLANGXX})
  # It uses both cores for a minute on a first run: the CPU lock (below, "Scheduling").
  set_tests_properties(core.clang_build PROPERTIES TIMEOUT 1800 RESOURCE_LOCK bsw_cpu COST 76
                       PASS_REGULAR_EXPRESSION "golden initial states pass under clang")
endif()

# The scenario loader fuzzed with libFuzzer under ASan and UBSan (clang; into fuzz/ of this build
# folder), for BSW_FUZZ_SECONDS (30 by default), seeded with every shipped scenario.
find_program(BSW_FUZZ_CLANGXX NAMES clang++ clang++-14)
set(BSW_FUZZ_SECONDS 30 CACHE STRING "How long core.fuzz_scenario fuzzes the scenario loader [s]")
add_test(NAME core.fuzz_scenario COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fuzz.sh
         ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/fuzz-core ${BSW_FUZZ_CLANGXX} ${BSW_FUZZ_SECONDS})
set_tests_properties(core.fuzz_scenario PROPERTIES TIMEOUT 1800 RESOURCE_LOCK bsw_cpu COST 85 PASS_REGULAR_EXPRESSION "fuzz: no finding")

# The executables, the report and the multi-process runs: a Python harness (tests/py) on Debian's
# python3-pytest, run by Debian's interpreter (the one with matplotlib, numpy and PIL; another
# python3 may come first on PATH). -B: no __pycache__ in the source tree.
set(BSW_TEST_PYTHON /usr/bin/python3 CACHE FILEPATH "Debian's Python 3 with pytest, matplotlib, numpy and PIL")
set(bsw_pytest ${BSW_TEST_PYTHON} -B -m pytest)
set(bsw_py ${CMAKE_CURRENT_SOURCE_DIR}/py)
# A pytest session whose every test skipped exits 77 (tests/py/conftest.py): CTest says "Skipped".
set(bsw_skip_code 77)

# The harness's skip rule itself: all skipped exits 77, BSW_REQUIRE_ALL=1 makes a skip fail.
add_test(NAME harness.skips COMMAND ${bsw_pytest} ${bsw_py}/test_skips.py --build-dir ${PROJECT_BINARY_DIR})
set_tests_properties(harness.skips PROPERTIES TIMEOUT 300 LABELS quick)

# The executables' own behaviour: exit codes, error messages, the generator, signals.
add_test(NAME cli.executables COMMAND ${bsw_pytest} ${bsw_py}/test_cli.py --build-dir ${PROJECT_BINARY_DIR})
set_tests_properties(cli.executables PROPERTIES TIMEOUT 300 LABELS quick)

# Two bsw_simulate processes write the same run folder, byte for byte.
add_test(NAME sim.determinism_across_processes COMMAND ${bsw_pytest} ${bsw_py}/test_determinism.py
         --build-dir ${PROJECT_BINARY_DIR})
set_tests_properties(sim.determinism_across_processes PROPERTIES TIMEOUT 300)

# The run-folder format: the C++ writer's headers and version are the Python reader's
# (scripts/bsw_runfolder.py) and docs/run-folder.md's.
add_test(NAME runfolder.format COMMAND ${bsw_pytest} ${bsw_py}/test_runfolder.py --build-dir ${PROJECT_BINARY_DIR})
set_tests_properties(runfolder.format PROPERTIES TIMEOUT 300 LABELS quick)

# The docs point at things that exist: every relative link and repository path named in README.md,
# docs/*.md, RELIABILITY.md, BENCHMARKS.md and scenarios/README.md resolves (no build needed).
add_test(NAME docs.links COMMAND ${bsw_pytest} ${bsw_py}/test_docs.py)
set_tests_properties(docs.links PROPERTIES TIMEOUT 60)

# The plots and the report of a run folder (scripts/report.py).
add_test(NAME report.figures_and_errors COMMAND ${bsw_pytest} ${bsw_py}/test_report.py --build-dir ${PROJECT_BINARY_DIR})
set_tests_properties(report.figures_and_errors PROPERTIES TIMEOUT 300 RESOURCE_LOCK bsw_cpu)

# Every shipped scenario (scenarios/*.yaml) flown in process to its end, each phase judged.
add_test(NAME scenarios.every_shipped_scenario COMMAND ${bsw_pytest} ${bsw_py}/test_scenarios.py
         --build-dir ${PROJECT_BINARY_DIR})
set_tests_properties(scenarios.every_shipped_scenario PROPERTIES TIMEOUT 600 LABELS quick)

# The installed package works for a project that builds on the core.
add_test(NAME package.find_package COMMAND ${bsw_pytest} ${bsw_py}/test_package.py --build-dir ${PROJECT_BINARY_DIR})
set_tests_properties(package.find_package PROPERTIES TIMEOUT 300)

# The swarm over DDS: several processes on loopback, each case (a class of tests/py/test_dds.py)
# on its own domain, from BSW_TEST_DOMAIN_BASE on; give each person's build its own range.
if(BSW_WITH_DDS)
  # Another vendor's subscriber (Cyclone DDS from Debian) on the project's IDL.
  find_package(CycloneDDS REQUIRED)
  find_program(BSW_IDLC idlc REQUIRED)
  add_subdirectory(cyclone)
  add_subdirectory(bench)
  add_subdirectory(probe)
  add_subdirectory(registry)
  add_subdirectory(rogue)
  # The topic registry against the QoS file, the IDL and docs/dds.md's tables (no participant).
  add_test(NAME dds.registry COMMAND ${bsw_pytest} ${bsw_py}/test_registry.py --build-dir ${PROJECT_BINARY_DIR})
  set_tests_properties(dds.registry PROPERTIES TIMEOUT 120 LABELS quick)
  set(BSW_TEST_DOMAIN_BASE 101 CACHE STRING "DDS domain of the first DDS test case (the others follow it)")
  set(bsw_dds_domain ${BSW_TEST_DOMAIN_BASE})
  # Each case: its CTest name and the pytest class that flies it (test_dds.py, or, for third-party
  # Fast DDS participants beside the swarm, test_typeobject.py: a plain participant that joins it
  # and a Discovery Server that serves it, on port 11811 + the case's domain; test_lan.py: the
  # swarm on a LAN of network namespaces, scripts/run_lan.sh, as root, and
  # docs/deployment-example.md's commands run on one).
  set(bsw_cases lockstep_equals_inprocess realtime_converges signals neighbours_only commands cyclone_subscriber
      third_party_participant discovery_server lossy_lockstep transport
      rogue_samples stale_shared_memory overload agent_killed leader_killed leader_restarted quadrotor_lockstep host_stalled
      lan_lockstep lan_discovery_server lan_interrupted lan_loss lan_cuts
      credentials security_refusals lan_security deployment_example lockstep_reference_outage)
  set(bsw_classes test_dds.py::TestLockstepEqualsInprocess test_dds.py::TestRealtimeConverges test_dds.py::TestSignals
      test_dds.py::TestNeighboursOnly test_dds.py::TestCommands test_dds.py::TestCycloneSubscriber
      test_typeobject.py::TestThirdPartyParticipant test_typeobject.py::TestDiscoveryServer
      test_dds.py::TestLossyLockstep test_dds.py::TestTransport test_dds.py::TestRogueSamples
      test_dds.py::TestStaleSharedMemory test_dds.py::TestOverload test_dds.py::TestAgentKilled
      test_dds.py::TestLeaderProcessKilled test_dds.py::TestLeaderProcessRestarted test_dds.py::TestQuadrotorLockstep
      test_dds.py::TestHostStalled test_lan.py::TestLanLockstep test_lan.py::TestLanDiscoveryServer test_lan.py::TestLanInterrupted
      test_lan.py::TestLanLoss test_lan.py::TestLanCuts
      test_security.py::TestCredentials test_security.py::TestSecurityRefusals
      test_lan.py::TestLanSecurity test_lan.py::TestDeploymentExample test_dds.py::TestReferenceOutageLockstep)
  # Scheduling. CTest runs two tests at once on two cores (scripts/test.sh: -j nproc), and each DDS
  # case has domains, ports, LAN and namespaces of its own, so any two could share the machine;
  # what they must not share is what their assertions need. A real-time flight mostly sleeps (the
  # whole real-time square on two 4-UAV LANs at once: 0.7 of a core) and its loops run under
  # SCHED_FIFO, above any normal process: dds.overload shows the 200 Hz square passing every
  # phase beside two CPU hogs. A lockstep flight, a build or the plots keep both cores busy and
  # merely take longer beside another. So a case that flies in real time takes the lock
  # bsw_realtime, and a CPU-bound one bsw_cpu: at most one of each at a time, a real-time flight
  # beside a CPU-bound case. The LAN cases take bsw_realtime whatever their clock: tearing down a
  # LAN stalled a real-time flight beside it for 100 ms. Alone (RUN_SERIAL): dds.overload (it
  # loads the machine on purpose and asserts what that does), dds.tsan_agent (its instrumented
  # agents run at normal priority and need the cores) and dds.lan_security (the secured
  # handshakes cost CPU, and the silent-pair mend waits in real time). COST (seconds measured
  # here) starts the longest first on a fresh build folder; CTest keeps its own figures after.
  # The cases that fly both clocks at once take both locks: beside another CPU-bound case their
  # lockstep half starved, and an agent stopped and continued under the simulated clock took a
  # status queued before its stop for its neighbours' newest step (dds.signals, in a run of the
  # suite here).
  set(bsw_realtime_cases realtime_converges third_party_participant discovery_server transport leader_killed
      lan_lockstep lan_discovery_server lan_interrupted lan_loss lan_cuts credentials security_refusals deployment_example)
  set(bsw_both_cases signals rogue_samples stale_shared_memory agent_killed leader_restarted)
  set(bsw_cpu_cases lockstep_equals_inprocess neighbours_only commands cyclone_subscriber lossy_lockstep quadrotor_lockstep
      host_stalled lockstep_reference_outage)
  set(bsw_serial_cases overload lan_security)
  # The quick tier's DDS case (scripts/test.sh --quick flies it over 20 s: BSW_LOCKSTEP_DURATION).
  set(bsw_quick_cases lockstep_equals_inprocess)
  set(bsw_costs lan_loss 228 lockstep_equals_inprocess 167 lan_cuts 77 agent_killed 70 signals 66 leader_restarted 55)
  foreach(case class IN ZIP_LISTS bsw_cases bsw_classes)
    add_test(NAME dds.${case} COMMAND ${bsw_pytest} ${bsw_py}/${class}
             --build-dir ${PROJECT_BINARY_DIR} --domain ${bsw_dds_domain})
    set_tests_properties(dds.${case} PROPERTIES TIMEOUT 900 SKIP_RETURN_CODE ${bsw_skip_code})
    if(case IN_LIST bsw_realtime_cases)
      set_tests_properties(dds.${case} PROPERTIES RESOURCE_LOCK bsw_realtime)
    elseif(case IN_LIST bsw_cpu_cases)
      set_tests_properties(dds.${case} PROPERTIES RESOURCE_LOCK bsw_cpu)
    elseif(case IN_LIST bsw_both_cases)
      set_tests_properties(dds.${case} PROPERTIES RESOURCE_LOCK "bsw_realtime;bsw_cpu")
    elseif(case IN_LIST bsw_serial_cases)
      set_tests_properties(dds.${case} PROPERTIES RUN_SERIAL TRUE)
    else()
      message(FATAL_ERROR "tests/CMakeLists.txt: DDS case ${case} has no scheduling class")
    endif()
    if(case IN_LIST bsw_quick_cases)
      set_tests_properties(dds.${case} PROPERTIES LABELS quick)
    endif()
    list(FIND bsw_costs ${case} bsw_at)
    if(bsw_at GREATER -1)
      math(EXPR bsw_at "${bsw_at} + 1")
      list(GET bsw_costs ${bsw_at} bsw_cost)
      set_tests_properties(dds.${case} PROPERTIES COST ${bsw_cost})
    endif()
    math(EXPR bsw_dds_domain "${bsw_dds_domain} + 1")
  endforeach()
  # The agent process built with ThreadSanitizer flies the real-time square (tests/tsan.sh; into
  # tsan/ of this build folder): no race between its DDS listener threads and its control loop.
  # Its build is a case of its own, CPU-bound like the other builds; the flight runs alone.
  if(NOT BSW_TSAN)
    add_test(NAME dds.tsan_build COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tsan.sh --build-only ${PROJECT_SOURCE_DIR}
             ${PROJECT_BINARY_DIR} ${PROJECT_BINARY_DIR}/tsan ${bsw_dds_domain})
    set_tests_properties(dds.tsan_build PROPERTIES TIMEOUT 1800 RESOURCE_LOCK bsw_cpu COST 70 FIXTURES_SETUP bsw_tsan_agent
                         PASS_REGULAR_EXPRESSION "tsan: bsw_agent built with ThreadSanitizer")
    add_test(NAME dds.tsan_agent COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tsan.sh ${PROJECT_SOURCE_DIR}
             ${PROJECT_BINARY_DIR} ${PROJECT_BINARY_DIR}/tsan ${bsw_dds_domain})
    set_tests_properties(dds.tsan_agent PROPERTIES TIMEOUT 1800 RUN_SERIAL TRUE FIXTURES_REQUIRED bsw_tsan_agent
                         PASS_REGULAR_EXPRESSION "tsan: no race")
  endif()
endif()

# The laws' library alone flies a formation: linked with bearingswarm::laws and Catch2 only (no
# yaml-cpp, no run folder, no simulator), so a dependency creeping into the laws fails its link.
add_executable(bsw_laws_test laws/test_laws_alone.cpp)
target_link_libraries(bsw_laws_test PRIVATE bearingswarm::laws Catch2::Catch2 bsw_flags)
add_test(NAME core.laws_alone COMMAND bsw_laws_test)

# The executables stay thin: no function in agent/, leader/ or monitor/ over 60 lines, and
# agent/agent.cpp under 500 (tests/py/test_shape.py).
add_test(NAME shape.executables COMMAND ${bsw_pytest} ${bsw_py}/test_shape.py)
set_tests_properties(shape.executables PROPERTIES TIMEOUT 60 LABELS quick)
