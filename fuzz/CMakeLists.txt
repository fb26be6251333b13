# libFuzzer targets (FURROW_BUILD_FUZZERS, clang only): cmake --preset fuzz && cmake --build build-fuzz,
# then bash scripts/fuzz.sh. The preset compiles the engine and io/ with -fsanitize=fuzzer-no-link,
# address and undefined (coverage and sanitizers everywhere); the targets add libFuzzer's main.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "FURROW_BUILD_FUZZERS needs clang (cmake --preset fuzz; scripts/install-deps.sh installs clang)")
endif()
foreach(target fuzz_scene fuzz_state)
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE furrow_io furrow_engine)
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
