# Wire types, generated at build time by fastddsgen (with TypeObjects, so that tools and other
# vendors can discover them), and the DDS support library shared by agent, leader and monitor.
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
find_program(FASTDDSGEN fastddsgen REQUIRED)

set(BSW_IDL ${CMAKE_CURRENT_SOURCE_DIR}/bearingswarm.idl)
set(BSW_GEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/gen)
set(BSW_GEN_SOURCES
  ${BSW_GEN_DIR}/bearingswarm.cxx
  ${BSW_GEN_DIR}/bearingswarmPubSubTypes.cxx
  ${BSW_GEN_DIR}/bearingswarmTypeObject.cxx)
add_custom_command(
  OUTPUT ${BSW_GEN_SOURCES} ${BSW_GEN_DIR}/bearingswarm.h ${BSW_GEN_DIR}/bearingswarmPubSubTypes.h
         ${BSW_GEN_DIR}/bearingswarmTypeObject.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${BSW_GEN_DIR}
  COMMAND ${FASTDDSGEN} -typeobject -replace -d ${BSW_GEN_DIR} ${BSW_IDL} > ${BSW_GEN_DIR}/fastddsgen.log
  DEPENDS ${BSW_IDL}
  COMMENT "fastddsgen ${BSW_IDL}"
  VERBATIM)

# Generated code: compiled without the project's warnings-as-errors.
add_library(bsw_idl STATIC ${BSW_GEN_SOURCES})
add_library(bearingswarm::idl ALIAS bsw_idl)
target_include_directories(bsw_idl SYSTEM PUBLIC ${BSW_GEN_DIR})
target_compile_features(bsw_idl PUBLIC cxx_std_17)
target_link_libraries(bsw_idl PUBLIC fastrtps fastcdr)
set_target_properties(bsw_idl PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The DDS layer (idl/dds, included as "dds/..."): participant, topic registry, IDL <-> core
# conversions, the options of a DDS process, DDS-Security (OpenSSL checks the credentials).
add_library(bsw_dds STATIC dds/participant.cpp dds/transport.cpp dds/topics.cpp dds/convert.cpp dds/node.cpp
            dds/security.cpp dds/permissions.cpp)
add_library(bearingswarm::dds ALIAS bsw_dds)
target_include_directories(bsw_dds PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
find_package(OpenSSL REQUIRED)
target_link_libraries(bsw_dds PUBLIC bsw_idl bearingswarm::core bearingswarm::process spdlog::spdlog CLI11::CLI11
                      PRIVATE bsw_flags OpenSSL::Crypto)

# The QoS profiles, found by every executable in share/bearingswarm beside its bin folder
# (dds/node.hpp, default_qos_file): installed there, and copied to the same place in the build
# tree (build/share/bearingswarm, beside build/agent ...), again whenever the file changes.
set(BSW_QOS_FILE ${CMAKE_CURRENT_SOURCE_DIR}/bearingswarm_qos.xml)
set(BSW_BUILD_QOS_FILE ${PROJECT_BINARY_DIR}/share/bearingswarm/bearingswarm_qos.xml CACHE INTERNAL
    "The build tree's copy of the QoS profiles")
configure_file(${BSW_QOS_FILE} ${BSW_BUILD_QOS_FILE} COPYONLY)
# Not CMAKE_INSTALL_DATADIR: the executables look exactly in ../share/bearingswarm.
install(FILES ${BSW_QOS_FILE} DESTINATION share/bearingswarm)

# DDS-Security's documents of a scenario's swarm (scripts/make_credentials.sh signs them).
add_executable(bsw_permissions bsw_permissions.cpp)
target_link_libraries(bsw_permissions PRIVATE bsw_dds CLI11::CLI11 bsw_flags)
install(TARGETS bsw_permissions RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
