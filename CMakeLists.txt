cmake_minimum_required(VERSION 3.16)
project(hilsim VERSION 0.1.0 LANGUAGES C)

option(HS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(HS_BUILD_TESTS "Build the test suite" ON)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
set(CMAKE_C_FLAGS_RELWITHDEBINFO "-O2 -g")

add_compile_options(-Wall -Wextra -Werror -Wshadow -Wstrict-prototypes)
add_compile_definitions(_GNU_SOURCE)
option(HS_FUZZ "Build the libFuzzer target (clang); instruments everything for coverage" OFF)
if(HS_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(HS_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(PkgConfig REQUIRED)
pkg_check_modules(INIH REQUIRED IMPORTED_TARGET inih)
pkg_check_modules(LAPACKE REQUIRED IMPORTED_TARGET lapacke)
find_library(CSV_LIB csv REQUIRED)
find_library(M_LIB m REQUIRED)
find_package(Threads REQUIRED)

# Presets: presets/<name>.ini compiled into the library, so a fresh build
# finds them without an install step.
file(GLOB HS_PRESET_FILES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/presets/*.ini)
set(HS_PRESETS_C ${CMAKE_BINARY_DIR}/generated/hs_presets.c)
add_custom_command(
  OUTPUT ${HS_PRESETS_C}
  COMMAND ${CMAKE_COMMAND} -DOUT=${HS_PRESETS_C} -DIN="${HS_PRESET_FILES}"
          -P ${CMAKE_SOURCE_DIR}/cmake/embed_presets.cmake
  DEPENDS ${HS_PRESET_FILES} ${CMAKE_SOURCE_DIR}/cmake/embed_presets.cmake
  COMMENT "Embedding motor presets")

add_library(hilsim STATIC
  src/util/hs_status.c
  src/util/hs_format.c
  src/util/hs_csv.c
  src/util/hs_profile.c
  src/plant/hs_motor.c
  src/plant/hs_expm.c
  src/plant/hs_solver.c
  src/plant/hs_encoder.c
  src/plant/hs_plant.c
  src/rt/hs_ring.c
  src/rt/hs_stats.c
  src/rt/hs_rt_setup.c
  src/rt/hs_engine.c
  src/link/hs_proto.c
  src/link/hs_cobs.c
  src/link/hs_transport.c
  src/link/hs_udp.c
  src/link/hs_serial.c
  src/link/hs_link.c
  src/hil/hs_hil.c
  src/hil/hs_trace.c
  src/hil/hs_record.c
  src/scenario/hs_metrics.c
  src/scenario/hs_scenario.c
  src/scenario/hs_faults.c
  src/scenario/hs_assert.c
  src/scenario/hs_scenario_run.c
  src/ecu/hs_ecu.c
  src/ident/hs_ident.c
  src/ident/hs_excite.c
  src/config/hs_ini.c
  src/config/hs_motor_config.c
  ${HS_PRESETS_C})
target_include_directories(hilsim PUBLIC ${CMAKE_SOURCE_DIR}/include
                                  PRIVATE ${CMAKE_SOURCE_DIR}/src/util)
find_package(ZLIB REQUIRED)
target_link_libraries(hilsim PUBLIC PkgConfig::INIH PkgConfig::LAPACKE ZLIB::ZLIB ${CSV_LIB}
                      ${M_LIB} Threads::Threads)

add_executable(hilsim_ecu ecu/hilsim_ecu.c)
set_target_properties(hilsim_ecu PROPERTIES OUTPUT_NAME hilsim-ecu)
target_link_libraries(hilsim_ecu PRIVATE hilsim)

add_executable(hilsim_cli
  src/cli/main.c
  src/cli/cli_common.c
  src/cli/cli_rt.c
  src/cli/cmd_sim.c
  src/cli/cmd_latency.c
  src/cli/cmd_run.c
  src/cli/cmd_demo.c
  src/cli/cmd_replay.c
  src/cli/cmd_test.c
  src/cli/cmd_identify.c
  src/cli/cmd_excite.c)
set_target_properties(hilsim_cli PROPERTIES OUTPUT_NAME hilsim)
target_link_libraries(hilsim_cli PRIVATE hilsim)

add_executable(bench_link bench/bench_link.c)
target_link_libraries(bench_link PRIVATE hilsim)
add_executable(bench_step bench/bench_step.c)
target_link_libraries(bench_step PRIVATE hilsim)

install(TARGETS hilsim hilsim_cli hilsim_ecu)
install(DIRECTORY include/hilsim DESTINATION include)

if(HS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# The plant's step loop is written to be vectorised; -O3 lets gcc do it.
# -fno-trapping-math lets it evaluate both sides of a select (the code never
# reads the floating-point exception flags).
set_source_files_properties(src/plant/hs_plant.c PROPERTIES COMPILE_OPTIONS "-O3;-fno-trapping-math")
