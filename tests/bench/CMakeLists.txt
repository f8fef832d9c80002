add_executable(bsw_pingpong pingpong.cpp)
target_link_libraries(bsw_pingpong PRIVATE bearingswarm::dds CLI11::CLI11 bsw_flags)
target_compile_definitions(bsw_pingpong PRIVATE BSW_BUILD_QOS_FILE="${BSW_BUILD_QOS_FILE}")
