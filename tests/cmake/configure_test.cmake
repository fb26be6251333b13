# furrow tests — the build itself, run with `cmake -P` by ctest (tests/CMakeLists.txt). Configures furrow
# in a fresh folder and checks the outcome; configure only, nothing is compiled.
#   MODE=no_benchmark: Google Benchmark hidden: the configure succeeds, says why furrow_bench is not
#                      built, and writes compile_commands.json.
#   MODE=subproject:   furrow added by another project (add_subdirectory): its benchmarks are off.
# Inputs: SOURCE (furrow's source folder), BINARY (a scratch folder), GENERATOR.
file(REMOVE_RECURSE ${BINARY})
if(MODE STREQUAL "no_benchmark")
  execute_process(COMMAND ${CMAKE_COMMAND} -S ${SOURCE} -B ${BINARY} -G ${GENERATOR} -DCMAKE_DISABLE_FIND_PACKAGE_benchmark=ON
                          -DFURROW_BUILD_BENCH=ON -DFURROW_BUILD_TESTS=OFF
                  RESULT_VARIABLE result OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT result EQUAL 0)
    message(FATAL_ERROR "configure without Google Benchmark failed (${result}):\n${out}\n${err}")
  endif()
  if(NOT out MATCHES "Google Benchmark not found, furrow_bench is not built")
    message(FATAL_ERROR "no message saying furrow_bench is not built:\n${out}\n${err}")
  endif()
  if(NOT EXISTS ${BINARY}/compile_commands.json)
    message(FATAL_ERROR "no compile_commands.json in ${BINARY}")
  endif()
elseif(MODE STREQUAL "subproject")
  execute_process(COMMAND ${CMAKE_COMMAND} -S ${CMAKE_CURRENT_LIST_DIR}/subproject -B ${BINARY} -G ${GENERATOR}
                          -DFURROW_SOURCE=${SOURCE} -DFURROW_BUILD_TESTS=OFF
                  RESULT_VARIABLE result OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT result EQUAL 0)
    message(FATAL_ERROR "configure of a project that adds furrow failed (${result}):\n${out}\n${err}")
  endif()
else()
  message(FATAL_ERROR "MODE must be no_benchmark or subproject")
endif()
