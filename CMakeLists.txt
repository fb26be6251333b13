cmake_minimum_required(VERSION 3.25)
project(furrow VERSION 0.1.0 LANGUAGES CXX)

# FURROW_BUILD_APP (the SDL2 + ImGui window) is defined below, ON when SDL2 and Dear ImGui are found.
option(FURROW_BUILD_HEADLESS "Build the furrow command line (headless runs)" ON)
option(FURROW_BUILD_TESTS "Build the GoogleTest suite" ON)
# Benchmarks: on when furrow is the top-level project (not when another project adds it with
# add_subdirectory or FetchContent); skipped with a message when Google Benchmark is missing (bench/).
option(FURROW_BUILD_BENCH "Build the benchmarks (Google Benchmark and the whole-run tools in bench/)" ${PROJECT_IS_TOP_LEVEL})
option(FURROW_WERROR "Treat warnings as errors" OFF)
option(FURROW_BUILD_FUZZERS "Build the libFuzzer targets in fuzz/ (clang; cmake --preset fuzz)" OFF)

# compile_commands.json in the build folder, for clangd and clang-tidy. CMake leaves the cache entry
# empty unless the user (or the CMAKE_EXPORT_COMPILE_COMMANDS environment variable) sets it: theirs wins.
if("${CMAKE_EXPORT_COMPILE_COMMANDS}" STREQUAL "")
  set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

# Release builds target any x86-64 machine with AVX2 and FMA (never -march=native).
set(FURROW_ARCH_FLAGS "")
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  set(FURROW_ARCH_FLAGS -mavx2 -mfma)
endif()

# No floating-point contraction (a * b + c fused into one FMA): the contact law is one source for the
# scalar and the AVX2 paths (engine/src/pair_law.h), and they give the same bits only if neither fuses.
add_compile_options(-ffp-contract=off)

add_library(furrow_warnings INTERFACE)
target_compile_options(furrow_warnings INTERFACE -Wall -Wextra -Wpedantic $<$<CXX_COMPILER_ID:GNU>:-Wshadow=local>)
if(FURROW_WERROR)
  target_compile_options(furrow_warnings INTERFACE -Werror)
endif()

find_package(Threads REQUIRED)

# The physics library: no OpenGL, SDL, ImGui or file formats in it.
add_library(furrow_engine
  engine/src/activity.cpp
  engine/src/bed.cpp
  engine/src/coarse_grain.cpp
  engine/src/field_table.cpp
  engine/src/contact_law.cpp
  engine/src/contacts.cpp
  engine/src/inspect.cpp
  engine/src/integrate.cpp
  engine/src/neighbor_list.cpp
  engine/src/observables.cpp
  engine/src/plow.cpp
  engine/src/simd.cpp
  engine/src/stability.cpp
  engine/src/state.cpp
  engine/src/thread_pool.cpp
  engine/src/world.cpp)
target_include_directories(furrow_engine PUBLIC engine/include PRIVATE engine/src)
target_compile_options(furrow_engine PRIVATE ${FURROW_ARCH_FLAGS})
# The pair kernel a second time with AVX-512, chosen at run time where the CPU has it (furrow/simd.h);
# the rest of the engine stays AVX2. Still no contraction: the same bits as the AVX2 kernel.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  target_sources(furrow_engine PRIVATE engine/src/contacts_avx512.cpp)
  set_source_files_properties(engine/src/contacts_avx512.cpp PROPERTIES COMPILE_OPTIONS "-mavx512f;-mavx512dq;-mavx512vl")
  target_compile_definitions(furrow_engine PRIVATE FURROW_AVX512_KERNEL)
endif()
# The slip face is fitted with the analysis library's least squares (no I/O in either).
target_link_libraries(furrow_engine PUBLIC Threads::Threads PRIVATE furrow_analysis furrow_warnings)

# The analysis of a run's time series (steady window, block errors, spectra, fits): numbers in,
# numbers out, no files and no GL, shared by summary.json, the app's plots and sweeps.
# Eigen (header-only) solves the least-squares fits.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
add_library(furrow_analysis analysis/src/spectrum.cpp analysis/src/statistics.cpp analysis/src/fit.cpp
            analysis/src/steady.cpp analysis/src/friction.cpp analysis/src/rheology.cpp analysis/src/ripples.cpp
            analysis/src/shear_band.cpp)
target_include_directories(furrow_analysis PUBLIC analysis/include)
target_link_libraries(furrow_analysis PRIVATE Eigen3::Eigen furrow_warnings)

# Plots: one description and layout of a figure (ticks, legend, error bars, fitted lines, log axes) with a
# CPU rasterizer writing PNG (stb_image_write, the 5x7 font of app/render/font.h): headless, no GL. The
# app's ImGui widget (app/gui/plot.h) draws the same layout; furrow sweep writes its figures with it.
find_path(FURROW_STB_INCLUDE stb_image_write.h PATH_SUFFIXES stb REQUIRED)
add_library(furrow_plot plot/src/plot.cpp plot/src/raster.cpp)
target_include_directories(furrow_plot PUBLIC plot/include PRIVATE app/render)
target_include_directories(furrow_plot SYSTEM PRIVATE ${FURROW_STB_INCLUDE})
# The PNG encoder's deflate (plot/src/raster.cpp): ISA-L's igzip (Debian libisal-dev).
find_path(FURROW_ISAL_INCLUDE isa-l/igzip_lib.h REQUIRED)
find_library(FURROW_ISAL_LIBRARY isal REQUIRED)
target_include_directories(furrow_plot SYSTEM PRIVATE ${FURROW_ISAL_INCLUDE})
target_link_libraries(furrow_plot PUBLIC furrow_analysis PRIVATE ${FURROW_ISAL_LIBRARY} furrow_warnings)

# File formats beside the engine: bed files, scene files (toml++, header-only), outputs, headless runs.
# The default scene, the pyramid demo (furrow accuracy --stability's creep figure), version and commit are
# embedded at configure time (binaries run from any folder).
find_path(FURROW_TOMLPP_INCLUDE toml++/toml.h REQUIRED)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/assets/scenes/default.toml FURROW_DEFAULT_SCENE_TEXT)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/assets/scenes/pyramid.toml FURROW_PYRAMID_SCENE_TEXT)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS assets/scenes/default.toml assets/scenes/pyramid.toml)
execute_process(COMMAND git rev-parse --short=12 HEAD WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
                OUTPUT_VARIABLE FURROW_GIT_COMMIT OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT FURROW_GIT_COMMIT)
  set(FURROW_GIT_COMMIT unknown)
endif()
configure_file(io/build_info.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/build_info.cpp @ONLY)
add_library(furrow_io io/bed_file.cpp io/field_output.cpp io/vtk_xml.cpp)
target_sources(furrow_io PRIVATE io/scene_file.cpp io/toml_guard.cpp io/outputs.cpp io/timeseries.cpp io/json_text.cpp
               io/command.cpp io/bed.cpp io/scene_info.cpp io/field_recorder.cpp io/summary.cpp io/run_folder.cpp io/run.cpp io/sweep.cpp io/sweep_figures.cpp io/rheology.cpp io/surface.cpp
               io/accuracy.cpp
               ${CMAKE_CURRENT_BINARY_DIR}/generated/build_info.cpp)
target_include_directories(furrow_io PUBLIC io)
target_include_directories(furrow_io SYSTEM PRIVATE ${FURROW_TOMLPP_INCLUDE})
target_link_libraries(furrow_io PUBLIC furrow_engine furrow_analysis furrow_plot PRIVATE furrow_warnings)

if(FURROW_BUILD_HEADLESS)
  find_package(CLI11 CONFIG REQUIRED)
  add_executable(furrow app/main.cpp)
  target_link_libraries(furrow PRIVATE furrow_engine furrow_io CLI11::CLI11 furrow_warnings)
endif()

# The renderer (OpenGL 3.3 core, functions loaded at run time, so it links no GL library) and the
# headless render command (OSMesa, PNG frames, an ffmpeg pipe). Shaders are embedded at build time.
find_library(FURROW_OSMESA_LIBRARY OSMesa)
find_path(FURROW_OSMESA_INCLUDE GL/osmesa.h)
find_path(FURROW_GLCOREARB_INCLUDE GL/glcorearb.h)
find_path(FURROW_STB_INCLUDE stb_image_write.h PATH_SUFFIXES stb)
if(FURROW_OSMESA_LIBRARY AND FURROW_OSMESA_INCLUDE AND FURROW_GLCOREARB_INCLUDE AND FURROW_STB_INCLUDE)
  set(FURROW_RENDER_DEFAULT ON)
else()
  set(FURROW_RENDER_DEFAULT OFF)
endif()
option(FURROW_BUILD_RENDER "Build the renderer and furrow render (needs libosmesa6-dev, libgl-dev, libstb-dev)" ${FURROW_RENDER_DEFAULT})
if(FURROW_BUILD_RENDER)
  if(NOT FURROW_RENDER_DEFAULT)
    message(FATAL_ERROR "FURROW_BUILD_RENDER needs OSMesa, GL/glcorearb.h and stb_image_write.h (bash scripts/install-deps.sh)")
  endif()
  file(GLOB FURROW_SHADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/shaders/*.glsl)
  add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/shaders.h
                     COMMAND ${CMAKE_COMMAND} -DSHADER_DIR=${CMAKE_CURRENT_SOURCE_DIR}/shaders
                             -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/generated/shaders.h -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_shaders.cmake
                     DEPENDS ${FURROW_SHADERS} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_shaders.cmake
                     COMMENT "Embedding shaders/*.glsl")
  add_library(furrow_render app/render/renderer.cpp app/render/snapshot.cpp app/render/gl_loader.cpp
              ${CMAKE_CURRENT_BINARY_DIR}/generated/shaders.h)
  target_include_directories(furrow_render PUBLIC app/render PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
  target_include_directories(furrow_render SYSTEM PUBLIC ${FURROW_GLCOREARB_INCLUDE})
  target_link_libraries(furrow_render PUBLIC furrow_engine PRIVATE furrow_warnings)
  find_package(CLI11 CONFIG REQUIRED)
  add_library(furrow_headless app/headless/offscreen_context.cpp app/headless/image_output.cpp
              app/headless/frame_worker.cpp app/headless/render_command.cpp)
  target_include_directories(furrow_headless PUBLIC app/headless)
  target_include_directories(furrow_headless SYSTEM PRIVATE ${FURROW_STB_INCLUDE} ${FURROW_OSMESA_INCLUDE})
  target_link_libraries(furrow_headless PUBLIC furrow_render furrow_io Threads::Threads
                        PRIVATE ${FURROW_OSMESA_LIBRARY} CLI11::CLI11 furrow_warnings)
  # The frames' pixel conversions (RGBA to yuv420p for the movie, to RGB for the PNGs) on the engine's
  # instruction set: the compiler vectorizes them to a third of the CPU (the same bytes; bench/RESULTS.md,
  # "Session 11: recording").
  set_source_files_properties(app/headless/image_output.cpp PROPERTIES COMPILE_OPTIONS "${FURROW_ARCH_FLAGS}")
  if(TARGET furrow)
    target_link_libraries(furrow PRIVATE furrow_headless)
    target_compile_definitions(furrow PRIVATE FURROW_HAVE_RENDER)
  endif()
endif()

# The interactive app: the simulation worker (GL-free, tested on its own) and the SDL2 + Dear ImGui
# window (libimgui-dev 1.86: the SDL2 and OpenGL3 backends are compiled from their sources, found below).
if(TARGET furrow_render)
  add_library(furrow_sim app/sim_worker.cpp app/demo.cpp)
  target_include_directories(furrow_sim PUBLIC app)
  target_link_libraries(furrow_sim PUBLIC furrow_render furrow_engine furrow_io Threads::Threads PRIVATE furrow_warnings)
endif()
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(FURROW_SDL2 QUIET IMPORTED_TARGET sdl2)
  pkg_check_modules(FURROW_IMGUI QUIET IMPORTED_TARGET imgui stb)
endif()
# The backends' sources and headers: looked for beside imgui's pkg-config prefix and include folders
# (Debian ships the sources under share/doc/libimgui-dev/examples/backends, the headers under
# include/imgui/backends); set FURROW_IMGUI_BACKENDS / FURROW_IMGUI_BACKEND_INCLUDE to use others.
find_path(FURROW_IMGUI_BACKENDS imgui_impl_sdl.cpp
          HINTS ${FURROW_IMGUI_imgui_PREFIX} ${FURROW_IMGUI_PREFIX} ${FURROW_IMGUI_INCLUDE_DIRS}
          PATH_SUFFIXES share/doc/libimgui-dev/examples/backends examples/backends backends
          DOC "Dear ImGui backend sources (imgui_impl_sdl.cpp, imgui_impl_opengl3.cpp)")
find_path(FURROW_IMGUI_BACKEND_INCLUDE imgui_impl_sdl.h
          HINTS ${FURROW_IMGUI_INCLUDE_DIRS} ${FURROW_IMGUI_BACKENDS}
          PATH_SUFFIXES backends imgui/backends
          DOC "Dear ImGui backend headers (imgui_impl_sdl.h, imgui_impl_opengl3.h)")
if(TARGET furrow_sim AND FURROW_SDL2_FOUND AND FURROW_IMGUI_FOUND AND FURROW_IMGUI_BACKENDS AND FURROW_IMGUI_BACKEND_INCLUDE)
  set(FURROW_APP_DEFAULT ON)
else()
  set(FURROW_APP_DEFAULT OFF)
endif()
option(FURROW_BUILD_APP "Build the SDL2 + ImGui app (needs libsdl2-dev, libimgui-dev and the renderer)" ${FURROW_APP_DEFAULT})
if(FURROW_BUILD_APP)
  if(NOT FURROW_APP_DEFAULT)
    message(FATAL_ERROR "FURROW_BUILD_APP needs the renderer, SDL2, Dear ImGui and its SDL2 and OpenGL3 backends' sources "
                        "(found: '${FURROW_IMGUI_BACKENDS}', headers '${FURROW_IMGUI_BACKEND_INCLUDE}') (bash scripts/install-deps.sh)")
  endif()
  # The backends are third-party code: compiled without our warnings, headers included as SYSTEM.
  add_library(furrow_imgui_backends STATIC ${FURROW_IMGUI_BACKENDS}/imgui_impl_sdl.cpp
              ${FURROW_IMGUI_BACKENDS}/imgui_impl_opengl3.cpp)
  target_include_directories(furrow_imgui_backends SYSTEM PUBLIC ${FURROW_IMGUI_BACKEND_INCLUDE})
  target_link_libraries(furrow_imgui_backends PUBLIC PkgConfig::FURROW_IMGUI PkgConfig::FURROW_SDL2 ${CMAKE_DL_LIBS})
  # Dear ImGui 1.86's GL loader (imgui_impl_opengl3_loader.h, as Debian ships it) lists 54 GL functions but
  # declares GL3WProcs::ptr[53]: its load loop writes the 54th through ptr[53], inside the union (whose
  # struct has 54 members) but past the array, which UBSan's bounds check stops (the asan preset). The
  # write is the library's; we do not patch it, only exempt these two files from that one check.
  target_compile_options(furrow_imgui_backends PRIVATE -fno-sanitize=bounds)
  add_library(furrow_gui app/gui/gui_app.cpp app/gui/widgets.cpp app/gui/plot.cpp app/gui/analysis.cpp app/gui/recording.cpp)
  target_include_directories(furrow_gui PUBLIC app/gui)
  target_include_directories(furrow_gui SYSTEM PRIVATE ${FURROW_STB_INCLUDE})
  target_link_libraries(furrow_gui PUBLIC furrow_sim furrow_io furrow_headless PRIVATE furrow_imgui_backends furrow_warnings)
  if(TARGET furrow)
    target_link_libraries(furrow PRIVATE furrow_gui)
    target_compile_definitions(furrow PRIVATE FURROW_HAVE_GUI)
  endif()
endif()

if(FURROW_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(FURROW_BUILD_BENCH)
  add_subdirectory(bench)
endif()

if(FURROW_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()
