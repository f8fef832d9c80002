# The scenario loader's libFuzzer target (tests/fuzz.sh builds it with clang, ASan and UBSan;
# CTest core.fuzz_scenario runs it for a bounded time).
add_executable(bsw_fuzz_scenario fuzz_scenario.cpp)
target_compile_options(bsw_fuzz_scenario PRIVATE -fsanitize=fuzzer)
target_link_options(bsw_fuzz_scenario PRIVATE -fsanitize=fuzzer)
target_link_libraries(bsw_fuzz_scenario PRIVATE bearingswarm::core bsw_flags)
