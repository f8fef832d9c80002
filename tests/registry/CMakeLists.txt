add_executable(bsw_topic_registry registry.cpp)
target_link_libraries(bsw_topic_registry PRIVATE bearingswarm::dds CLI11::CLI11 bsw_flags)
target_compile_definitions(bsw_topic_registry PRIVATE BSW_BUILD_QOS_FILE="${BSW_BUILD_QOS_FILE}")
