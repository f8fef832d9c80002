# A third-party subscriber built with Cyclone DDS and Cyclone's idlc, on the project's own IDL.
enable_language(C)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/bearingswarm.c ${CMAKE_CURRENT_BINARY_DIR}/bearingswarm.h
  COMMAND ${BSW_IDLC} -l c ${PROJECT_SOURCE_DIR}/idl/bearingswarm.idl
  WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
  DEPENDS ${PROJECT_SOURCE_DIR}/idl/bearingswarm.idl
  COMMENT "Cyclone idlc bearingswarm.idl"
  VERBATIM)
add_executable(bsw_cyclone_listener listener.c ${CMAKE_CURRENT_BINARY_DIR}/bearingswarm.c)
target_include_directories(bsw_cyclone_listener PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(bsw_cyclone_listener PRIVATE CycloneDDS::ddsc m)
