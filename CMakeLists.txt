cmake_minimum_required(VERSION 3.25)
project(bearingswarm VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Bearing-based formation control of quadrotor swarms with quaternion attitude synchronization")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

include(CTest)
include(CheckIPOSupported)
check_ipo_supported(RESULT BSW_IPO_SUPPORTED OUTPUT BSW_IPO_MESSAGE)
option(BSW_LTO "Link-time optimisation of Release builds (the control loop crosses translation units)" ${BSW_IPO_SUPPORTED})
if(BSW_LTO)
  set(CMAKE_INTERPROCEDURAL_OPTIMIZATION_RELEASE ON)
endif()
include(GNUInstallDirs)

option(BSW_WERROR "Treat warnings in the project's own code as errors" ON)
option(BSW_SANITIZE "Build with address and undefined-behaviour sanitizers" OFF)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)

# Warnings and flags for the project's own targets only.
add_library(bsw_flags INTERFACE)
target_compile_options(bsw_flags INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
                       $<$<BOOL:${BSW_WERROR}>:-Werror>)
# sqrt without errno lets the compiler inline it; results are unchanged (IEEE sqrt either way).
target_compile_options(bsw_flags INTERFACE -fno-math-errno)
if(BSW_SANITIZE)
  target_compile_options(bsw_flags INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer)
  target_link_options(bsw_flags INTERFACE -fsanitize=address,undefined)
endif()
# ThreadSanitizer for the project's own code (tests/tsan.sh: the agent process in a real-time
# run). Fast DDS itself is not instrumented; its locks are pthread's, which TSan intercepts.
option(BSW_TSAN "Build with ThreadSanitizer" OFF)
if(BSW_TSAN)
  target_compile_options(bsw_flags INTERFACE -fsanitize=thread -fno-omit-frame-pointer)
  target_link_options(bsw_flags INTERFACE -fsanitize=thread)
endif()

# The scenario loader's fuzz target (tests/fuzz.sh: clang with BSW_SANITIZE, no DDS): the core
# gets libFuzzer's coverage instrumentation, and any undefined behaviour stops the run.
option(BSW_FUZZ "Build the libFuzzer target of the scenario loader (clang only)" OFF)
if(BSW_FUZZ)
  target_compile_options(bsw_flags INTERFACE -fsanitize=fuzzer-no-link -fno-sanitize-recover=all)
endif()

option(BSW_WITH_DDS "Build the DDS processes (agent, leader, monitor); needs Fast DDS and fastddsgen" ON)

add_subdirectory(common)
add_subdirectory(sim)
if(BSW_WITH_DDS)
  add_subdirectory(idl)
  add_subdirectory(agent)
  add_subdirectory(leader)
  add_subdirectory(monitor)
endif()

if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
if(BSW_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
