find_package(GTest REQUIRED)
# Every test (and the furrow processes it starts) gets the LeakSanitizer suppressions of tests/lsan.supp:
# libOSMesa's own leak would otherwise fail the render and window tests under the asan preset.
set(FURROW_TEST_ENVIRONMENT "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan.supp:print_suppressions=0")
# The physics suite: one file per subsystem (STYLE.md). Each test compares against an analytic result
# or a conservation law with the tolerance stated next to it.
add_executable(furrow_tests
  test_contact_law.cpp
  test_coarse_grain.cpp
  test_collision.cpp
  test_integrators.cpp
  test_wall_friction.cpp
  test_energy_ledger.cpp
  test_live_controls.cpp
  test_periodic.cpp
  test_determinism.cpp
  test_blowup_guard.cpp
  test_validation.cpp
  test_state_file.cpp
  test_plowed_mass.cpp
  test_thread_pool.cpp
  test_activity.cpp
  test_plow_modes.cpp
  test_precision.cpp
  test_simd.cpp)
target_link_libraries(furrow_tests PRIVATE furrow_engine furrow_io furrow_warnings GTest::gtest_main)
target_include_directories(furrow_tests PRIVATE ${PROJECT_SOURCE_DIR}/engine/src)  # thread_pool.h, pair_law.h
target_compile_options(furrow_tests PRIVATE ${FURROW_ARCH_FLAGS})  # the AVX2 back end of the law, as the engine
include(GoogleTest)
gtest_discover_tests(furrow_tests DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "${FURROW_TEST_ENVIRONMENT}")

# The analysis library on its own (no engine, no files): analytic cases, seconds.
add_executable(furrow_analysis_library_tests test_analysis_library.cpp)
target_link_libraries(furrow_analysis_library_tests PRIVATE furrow_analysis furrow_warnings GTest::gtest_main)
gtest_discover_tests(furrow_analysis_library_tests DISCOVERY_TIMEOUT 60)

# The figure library (plot/): layout, the CPU rasterizer's pixels, PNG files; no GL, no window.
add_executable(furrow_plot_tests test_plot.cpp)
target_link_libraries(furrow_plot_tests PRIVATE furrow_plot furrow_analysis furrow_warnings GTest::gtest_main)
target_include_directories(furrow_plot_tests SYSTEM PRIVATE ${FURROW_STB_INCLUDE})
gtest_discover_tests(furrow_plot_tests DISCOVERY_TIMEOUT 60)

# Scene files, outputs and the furrow command line (io/, app/); the CLI tests run the built binary.
if(TARGET furrow)
  add_executable(furrow_io_tests test_scene_file.cpp test_cli.cpp test_accuracy.cpp test_steady_window.cpp test_toml_guard.cpp test_run_folder.cpp
                 test_sweep.cpp test_surface.cpp)
  target_link_libraries(furrow_io_tests PRIVATE furrow_io furrow_warnings GTest::gtest_main)
  target_compile_definitions(furrow_io_tests PRIVATE FURROW_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             FURROW_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/io_tests_tmp" FURROW_BINARY="$<TARGET_FILE:furrow>")
  add_dependencies(furrow_io_tests furrow)
  gtest_discover_tests(furrow_io_tests DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "${FURROW_TEST_ENVIRONMENT}")
  # furrow sweep --slurm against a real one-node Slurm started by the test (slurm-wlm, munge; as root).
  add_test(NAME SweepSlurm.JobArrayMatchesTheLocalSweep
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm_sweep.sh $<TARGET_FILE:furrow> ${CMAKE_CURRENT_BINARY_DIR}/slurm_test_tmp)
  set_tests_properties(SweepSlurm.JobArrayMatchesTheLocalSweep PROPERTIES TIMEOUT 1500)
  # ParaView's readers (VTK's own, Debian's python3-vtk9) read furrow run's .vti, .vtp and .pvd; skipped
  # (exit 77) only when python3-vtk9 is not installed.
  add_test(NAME ParaView.ReadersReadRunOutputs
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/paraview_readers.sh $<TARGET_FILE:furrow> ${CMAKE_CURRENT_BINARY_DIR}/paraview_test_tmp)
  set_tests_properties(ParaView.ReadersReadRunOutputs PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
endif()

# The renderer and furrow render on OSMesa (built with FURROW_BUILD_RENDER; the CLI tests run the binary).
if(TARGET furrow_headless AND TARGET furrow)
  add_executable(furrow_render_tests test_render.cpp)
  target_link_libraries(furrow_render_tests PRIVATE furrow_render furrow_headless furrow_warnings GTest::gtest_main)
  target_include_directories(furrow_render_tests SYSTEM PRIVATE ${FURROW_STB_INCLUDE})
  target_compile_definitions(furrow_render_tests PRIVATE FURROW_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/render_tests_tmp"
                             FURROW_BINARY="$<TARGET_FILE:furrow>")
  add_dependencies(furrow_render_tests furrow)
  gtest_discover_tests(furrow_render_tests DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "${FURROW_TEST_ENVIRONMENT}")
endif()

# The app's simulation worker: triple-buffer handoff, command queue, commands at step boundaries
# (also under ThreadSanitizer: cmake --preset tsan). The window test runs the binary under Xvfb.
if(TARGET furrow_sim)
  add_executable(furrow_app_tests test_sim_worker.cpp test_demo.cpp)
  target_link_libraries(furrow_app_tests PRIVATE furrow_sim furrow_warnings GTest::gtest_main)
  target_compile_definitions(furrow_app_tests PRIVATE FURROW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(furrow_app_tests DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "${FURROW_TEST_ENVIRONMENT}")
endif()
if(TARGET furrow_gui AND TARGET furrow)
  add_executable(furrow_gui_tests test_gui.cpp)
  target_link_libraries(furrow_gui_tests PRIVATE furrow_warnings GTest::gtest_main PkgConfig::FURROW_IMGUI)
  target_compile_definitions(furrow_gui_tests PRIVATE FURROW_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/gui_tests_tmp"
                             FURROW_BINARY="$<TARGET_FILE:furrow>" FURROW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(furrow_gui_tests furrow)
  # RUN_SERIAL: concurrent `xvfb-run -a` calls can pick the same display number and fail.
  gtest_discover_tests(furrow_gui_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE
                       ENVIRONMENT "${FURROW_TEST_ENVIRONMENT}")
  # The app's widgets in a bare ImGui context (no window): typed values, drags.
  add_executable(furrow_widget_tests test_widgets.cpp)
  target_link_libraries(furrow_widget_tests PRIVATE furrow_gui furrow_warnings GTest::gtest_main PkgConfig::FURROW_IMGUI)
  target_include_directories(furrow_widget_tests PRIVATE ${PROJECT_SOURCE_DIR}/app/gui)
  gtest_discover_tests(furrow_widget_tests DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "${FURROW_TEST_ENVIRONMENT}")
  add_executable(furrow_analysis_tests test_analysis.cpp)
  target_link_libraries(furrow_analysis_tests PRIVATE furrow_gui furrow_warnings GTest::gtest_main)
  gtest_discover_tests(furrow_analysis_tests DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "${FURROW_TEST_ENVIRONMENT}")
endif()

# The build: furrow configures without Google Benchmark (a message, not an error) and as another
# project's subproject (benchmarks off). Configure only; a few seconds each.
foreach(mode no_benchmark subproject)
  add_test(NAME CMake.Configure_${mode}
           COMMAND ${CMAKE_COMMAND} -DMODE=${mode} -DSOURCE=${PROJECT_SOURCE_DIR} -DBINARY=${CMAKE_CURRENT_BINARY_DIR}/cmake_${mode}
                   "-DGENERATOR=${CMAKE_GENERATOR}" -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/configure_test.cmake)
endforeach()
