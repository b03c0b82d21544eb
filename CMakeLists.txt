cmake_minimum_required(VERSION 3.16)
project(hilsim VERSION 0.1.0 LANGUAGES C ASM)
include(GNUInstallDirs)

option(HS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(HS_BUILD_TESTS "Build the test suite" ON)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
set(CMAKE_C_FLAGS_RELWITHDEBINFO "-O2 -g")

add_compile_options(-Wall -Wextra -Wshadow -Wstrict-prototypes)
# Warnings are errors in the project's own builds (make, CI: -DHS_WERROR=ON);
# a plain cmake, as a packager runs it with its own compiler and flags,
# warns without failing.
option(HS_WERROR "Treat compiler warnings as errors" OFF)
if(HS_WERROR)
  add_compile_options(-Werror)
endif()
# Bit-exactness (replay against the record, SIMD lanes against the scalar
# path, sim --realtime against sim) needs a*b+c rounded twice, as written:
# never fused into an FMA behind our back.
add_compile_options(-ffp-contract=off)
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
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)
pkg_check_modules(LIBXML2 REQUIRED IMPORTED_TARGET libxml-2.0)
# campaign results (libhilsim-campaign)
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson)
find_library(CSV_LIB csv REQUIRED)
# The web view, an optional part: libmicrohttpd (libmicrohttpd-dev) serves
# it, its feed's WebSocket framed by hilsim (src/web/hs_ws.c, SHA-1 and
# base64 from nettle: docs/web.md says why); uPlot (npm, pinned in
# src/web/page/package-lock.json; scripts/install-npm.sh, which make runs)
# draws it, embedded into the part with the page: chosen over Chart.js by
# bench/web_charts.sh (docs/web.md). It is on when uPlot is there; the
# command line serves the live view, so it is built with the part only.
set(HS_WEB_PAGE_DIR ${CMAKE_SOURCE_DIR}/src/web/page)
set(HS_UPLOT_DIR ${HS_WEB_PAGE_DIR}/node_modules/uplot/dist)
set(HS_WEB_HOW "run 'sh scripts/install-npm.sh' (make does), which installs uPlot with npm, then configure with -DHS_WEB=ON")
if(EXISTS ${HS_UPLOT_DIR}/uPlot.iife.min.js)
  option(HS_WEB "Build the web view (libhilsim-web) and the command line" ON)
else()
  option(HS_WEB "Build the web view (libhilsim-web) and the command line" OFF)
endif()
if(HS_WEB)
  if(NOT EXISTS ${HS_UPLOT_DIR}/uPlot.iife.min.js)
    message(FATAL_ERROR "HS_WEB is on but uPlot is missing from ${HS_UPLOT_DIR}: ${HS_WEB_HOW}, "
                        "or configure with -DHS_WEB=OFF (the libraries alone)")
  endif()
  pkg_check_modules(MHD REQUIRED IMPORTED_TARGET libmicrohttpd)
  pkg_check_modules(NETTLE REQUIRED IMPORTED_TARGET nettle)
  configure_file(src/web/hs_web_assets.S.in ${CMAKE_BINARY_DIR}/generated/hs_web_assets.S @ONLY)
  set_property(SOURCE ${CMAKE_BINARY_DIR}/generated/hs_web_assets.S APPEND PROPERTY
               OBJECT_DEPENDS ${HS_WEB_PAGE_DIR}/index.html ${HS_WEB_PAGE_DIR}/app.js
               ${HS_UPLOT_DIR}/uPlot.iife.min.js ${HS_UPLOT_DIR}/uPlot.min.css)
else()
  message(STATUS "hilsim: the web view is off, so are the command line and the tests; "
                 "the libraries are built. To turn it on: ${HS_WEB_HOW}")
  set(HS_BUILD_TESTS OFF)
endif()
find_library(M_LIB m REQUIRED)
find_package(Threads REQUIRED)

# Presets: presets/<name>.ini compiled into the library, so a fresh build
# finds them without an install step.
file(GLOB HS_PRESET_FILES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/presets/*.ini)
set(HS_PRESETS_C ${CMAKE_BINARY_DIR}/generated/hs_presets.c)
# the file list as one word, '|' between the files (a ';' would split the command)
string(REPLACE ";" "|" HS_PRESET_LIST "${HS_PRESET_FILES}")
add_custom_command(
  OUTPUT ${HS_PRESETS_C}
  COMMAND ${CMAKE_COMMAND} -DOUT=${HS_PRESETS_C} -DIN=${HS_PRESET_LIST}
          -P ${CMAKE_SOURCE_DIR}/cmake/embed_presets.cmake
  VERBATIM
  DEPENDS ${HS_PRESET_FILES} ${CMAKE_SOURCE_DIR}/cmake/embed_presets.cmake
  COMMENT "Embedding motor presets")

# The field table behind hs_struct_field(): every field the Python package
# mirrors (python/hilsim/_mirrors.py), laid out by this compiler.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
set(HS_ABI_FIELDS_C ${CMAKE_BINARY_DIR}/generated/hs_abi_fields.c)
add_custom_command(
  OUTPUT ${HS_ABI_FIELDS_C}
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/scripts/abi_fields.py
          ${CMAKE_SOURCE_DIR}/python/hilsim/_mirrors.py ${HS_ABI_FIELDS_C}
  VERBATIM
  DEPENDS ${CMAKE_SOURCE_DIR}/python/hilsim/_mirrors.py ${CMAKE_SOURCE_DIR}/scripts/abi_fields.py
  COMMENT "Generating the ABI field table from the Python mirrors")
set_property(SOURCE ${HS_ABI_FIELDS_C} APPEND PROPERTY INCLUDE_DIRECTORIES
  ${CMAKE_SOURCE_DIR}/src/session)

# The layers (docs/architecture.md): an include that goes the wrong way,
# or a file no layer claims, fails the build before the libraries compile.
file(GLOB_RECURSE HS_LAYERED_FILES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/*.[ch]
     ${CMAKE_SOURCE_DIR}/include/hilsim/*.h ${CMAKE_SOURCE_DIR}/ecu/*.[ch])
list(FILTER HS_LAYERED_FILES EXCLUDE REGEX "/node_modules/")
add_custom_command(
  OUTPUT ${CMAKE_BINARY_DIR}/layers.ok
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/scripts/check_layers.py ${CMAKE_SOURCE_DIR}
          --stamp ${CMAKE_BINARY_DIR}/layers.ok
  DEPENDS ${CMAKE_SOURCE_DIR}/scripts/check_layers.py ${CMAKE_SOURCE_DIR}/docs/architecture.md
          ${HS_LAYERED_FILES}
  COMMENT "Checking the layers' includes (scripts/check_layers.py)"
  VERBATIM)
add_custom_target(layers ALL DEPENDS ${CMAKE_BINARY_DIR}/layers.ok)

# ---- the libraries ----
# libhilsim-ecu: what an ECU links (the wire core, transports, the client);
# no LAPACK, no INI parser, no CSV. libhilsim: everything else. Each is
# built once as position-independent objects, then packed shared and
# static. Symbols are hidden unless marked HS_API.
set(HS_WIRE_SOURCES src/wire/hs_proto.c src/wire/hs_cobs.c src/wire/hs_crc32.c
  src/wire/hs_ecu_params.c)
set(HS_ECU_SOURCES
  ${HS_WIRE_SOURCES}
  src/util/hs_status.c
  src/link/hs_transport.c
  src/link/hs_udp.c
  src/link/hs_serial.c
  src/ecu/hs_ecu.c
  src/ecu/hs_ctl.c
  src/ctl/hs_ctl_law.c
  src/ctl/hs_ctl_law_f.c)
set(HS_LIB_SOURCES
  src/util/hs_profile.c
  src/plant/hs_motor.c
  src/plant/hs_expm.c
  src/plant/hs_solver.c
  src/plant/hs_encoder.c
  src/plant/hs_plant.c
  src/plant/hs_segment.c
  src/plant/hs_thermal.c
  src/plant/hs_driver.c
  src/plant/hs_plant_file.c
  src/rt/hs_stats.c
  src/rt/hs_rt_setup.c
  src/rt/hs_engine.c
  src/link/hs_link.c
  src/endpoint/hs_endpoint.c
  src/endpoint/hs_ep_wire.c
  src/endpoint/hs_ep_loopback.c
  src/endpoint/hs_ep_null.c
  src/endpoint/hs_ep_inproc.c
  src/endpoint/hs_ep_spawn.c
  src/endpoint/hs_target.c
  src/endpoint/hs_refecu.c
  src/hil/hs_hil.c
  src/hil/hs_trace.c
  src/hil/hs_record.c
  src/bench/hs_bench.c
  src/bench/hs_replay.c
  src/scenario/hs_metrics.c
  src/scenario/hs_scenario.c
  src/scenario/hs_faults.c
  src/scenario/hs_live.c
  src/scenario/hs_assert.c
  src/scenario/hs_scenario_run.c
  src/scenario/hs_scenario_ecu.c
  src/scenario/hs_ecu_clock.c
  src/campaign/hs_campaign.c
  src/session/hs_session.c
  src/session/hs_abi.c
  src/config/hs_motor_config.c
  ${HS_PRESETS_C}
  ${HS_ABI_FIELDS_C})

# Small internal helpers the parts use too: in the core, and a hidden copy
# in each shared part that names them. util: number formatting and parsing,
# CSV reading, the SPSC ring; conf: INI tables and the motor's keys.
set(HS_UTIL_SOURCES src/util/hs_format.c src/util/hs_parse.c src/util/hs_csv.c src/util/hs_registry.c
  src/rt/hs_ring.c)
set(HS_CONF_SOURCES src/config/hs_ini.c src/config/hs_motor_keys.c)
set(HS_IDENT_SOURCES src/ident/hs_ident.c src/ident/hs_ident_oe.c src/ident/hs_excite.c)
set(HS_FMI_SOURCES src/fmi/hs_fmu_vars.c src/fmi/hs_fmu_export.c src/fmi/hs_fmu_import.c
  src/fmi/hs_fmu_host.c src/fmi/hs_fmu_plant.c src/fmi/hs_fmi_part.c)
set(HS_PIL_SOURCES src/pil/hs_pil.c src/pil/hs_pil_lockstep.c src/pil/hs_ep_pil.c
  src/pil/hs_pil_target.c)
set(HS_CAN_SOURCES src/can/hs_dbc.c src/can/hs_canmap.c src/can/hs_socketcan.c
  src/can/hs_canlink.c src/endpoint/hs_ep_can.c)
set(HS_CAMPAIGN_SOURCES src/campaign/hs_campaign_run.c src/campaign/hs_run_result.c
  src/campaign/hs_junit.c)
set(HS_WEB_SOURCES src/web/hs_web_feed.c src/web/hs_web.c src/web/hs_ws.c
  ${CMAKE_BINARY_DIR}/generated/hs_web_assets.S)

find_package(ZLIB REQUIRED)

# hs_library(ID SOURCES ... [USES hilsim libraries below it] [DEPS outside
# libraries] [HELPERS util conf]): the sources built once as
# position-independent objects with hidden symbols (HS_API exports), packed
# as ID_shared and ID_static. The shared one links DEPS privately and must
# resolve every symbol; the static one passes them on. HELPERS: the shared
# one carries its own hidden copy of those helpers (the static one finds
# them in the core's archive).
foreach(h util conf)
  string(TOUPPER ${h} H)
  add_library(hilsim_${h}_obj OBJECT ${HS_${H}_SOURCES})
  target_include_directories(hilsim_${h}_obj PRIVATE ${CMAKE_SOURCE_DIR}/include ${CMAKE_SOURCE_DIR}/src/util)
  set_target_properties(hilsim_${h}_obj PROPERTIES POSITION_INDEPENDENT_CODE ON C_VISIBILITY_PRESET hidden)
endforeach()
target_link_libraries(hilsim_conf_obj PRIVATE PkgConfig::INIH)
set(HS_HELPER_LIBS_util csv)
set(HS_HELPER_LIBS_conf PkgConfig::INIH)
function(hs_library id)
  cmake_parse_arguments(A "" "" "SOURCES;USES;DEPS;HELPERS" ${ARGN})
  add_library(${id}_obj OBJECT ${A_SOURCES})
  add_dependencies(${id}_obj layers)
  target_include_directories(${id}_obj PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/include>
                                       PRIVATE ${CMAKE_SOURCE_DIR}/src/util)
  target_link_libraries(${id}_obj PRIVATE ${A_DEPS})
  set_target_properties(${id}_obj PROPERTIES POSITION_INDEPENDENT_CODE ON C_VISIBILITY_PRESET hidden)
  foreach(kind shared static)
    string(TOUPPER ${kind} KIND)
    add_library(${id}_${kind} ${KIND} $<TARGET_OBJECTS:${id}_obj>)
    target_include_directories(${id}_${kind} PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/include>
                                                    $<INSTALL_INTERFACE:include>)
    foreach(u ${A_USES})
      target_link_libraries(${id}_${kind} PUBLIC ${u}_${kind})
    endforeach()
  endforeach()
  target_link_libraries(${id}_shared PRIVATE ${A_DEPS})
  target_link_libraries(${id}_static PUBLIC ${A_DEPS})
  foreach(h ${A_HELPERS})
    target_sources(${id}_shared PRIVATE $<TARGET_OBJECTS:hilsim_${h}_obj>)
    target_link_libraries(${id}_shared PRIVATE ${HS_HELPER_LIBS_${h}})
  endforeach()
  set_target_properties(${id}_shared PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${HS_SOVERSION}
                        INSTALL_RPATH "$ORIGIN")
  if(NOT HS_SANITIZE AND NOT HS_FUZZ) # the sanitizer runtimes resolve at load time
    target_link_options(${id}_shared PRIVATE -Wl,--no-undefined)
  endif()
endfunction()

# ABI version: SOVERSION 0 while the ABI is unstable (see README).
set(HS_SOVERSION 0)
# libhilsim-ecu: what an ECU links (the wire core, transports, the client).
hs_library(hilsim_ecu SOURCES ${HS_ECU_SOURCES} DEPS ZLIB::ZLIB m)
target_compile_definitions(hilsim_ecu_obj PRIVATE HS_WIRE_ZLIB)
# libhilsim, the core: plant, engine, links, cycle, scenarios, sessions;
# the helpers in both its packs.
hs_library(hilsim SOURCES ${HS_LIB_SOURCES} USES hilsim_ecu
           DEPS PkgConfig::INIH csv m Threads::Threads)
# INFO's build id: the version as major << 16 | minor << 8 | patch
math(EXPR HS_BUILD_ID "(${PROJECT_VERSION_MAJOR} << 16) | (${PROJECT_VERSION_MINOR} << 8) | ${PROJECT_VERSION_PATCH}")
target_compile_definitions(hilsim_obj PRIVATE HS_BUILD_ID=${HS_BUILD_ID}u)
foreach(kind shared static)
  target_sources(hilsim_${kind} PRIVATE $<TARGET_OBJECTS:hilsim_util_obj> $<TARGET_OBJECTS:hilsim_conf_obj>)
endforeach()
# The optional parts, each over the core: CAN (SocketCAN, DBC matrices,
# their maps and E2E: libc only), identification (LAPACKE), FMI
# (libzip, libxml2: FMUs imported, run as plants, exported), campaigns run
# (libjansson: the supervisor, its engines, results and JUnit) and the web view (libmicrohttpd, nettle, the page and uPlot embedded).
hs_library(hilsim_ident HELPERS util SOURCES ${HS_IDENT_SOURCES} USES hilsim DEPS PkgConfig::LAPACKE m)
hs_library(hilsim_fmi HELPERS util conf SOURCES ${HS_FMI_SOURCES} USES hilsim
           DEPS PkgConfig::LIBZIP PkgConfig::LIBXML2 m Threads::Threads ${CMAKE_DL_LIBS})
hs_library(hilsim_can HELPERS util conf SOURCES ${HS_CAN_SOURCES} USES hilsim DEPS m)
hs_library(hilsim_pil HELPERS util SOURCES ${HS_PIL_SOURCES} USES hilsim)
hs_library(hilsim_campaign HELPERS util conf SOURCES ${HS_CAMPAIGN_SOURCES} USES hilsim
           DEPS PkgConfig::JANSSON m)
set(HS_LIBRARIES hilsim_ecu hilsim hilsim_can hilsim_pil hilsim_ident hilsim_fmi hilsim_campaign)
if(HS_WEB)
  hs_library(hilsim_web HELPERS util SOURCES ${HS_WEB_SOURCES} USES hilsim
             DEPS PkgConfig::MHD PkgConfig::NETTLE Threads::Threads m)
  list(APPEND HS_LIBRARIES hilsim_web)
endif()
foreach(id ${HS_LIBRARIES})
  string(REPLACE "_" "-" out ${id})
  set_target_properties(${id}_shared ${id}_static PROPERTIES OUTPUT_NAME ${out})
  string(REGEX REPLACE "^hilsim_" "" short ${id})
  set_target_properties(${id}_shared PROPERTIES EXPORT_NAME ${short})
  set_target_properties(${id}_static PROPERTIES EXPORT_NAME ${short}_static)
endforeach()

# The motor FMU's binary (hilsim fmu packs it): the plant and the FMI 3 and
# 2 entry points, nothing else (zoh and euler; backward Euler is not offered). No INI
# parser; only the FMI symbols are exported.
set(HS_FMU_SOURCES
  src/fmi/fmu/hs_fmu_model.c src/fmi/fmu/hs_fmu3.c src/fmi/fmu/hs_fmu2.c
  src/fmi/hs_fmu_vars.c src/config/hs_motor_keys.c
  src/plant/hs_motor.c src/plant/hs_expm.c src/plant/hs_solver.c src/plant/hs_encoder.c
  src/plant/hs_plant.c src/plant/hs_segment.c src/plant/hs_thermal.c src/plant/hs_driver.c
  src/util/hs_status.c)
add_library(hilsim_motor_fmu SHARED ${HS_FMU_SOURCES})
target_include_directories(hilsim_motor_fmu PRIVATE ${CMAKE_SOURCE_DIR}/include ${CMAKE_SOURCE_DIR}/src/util)

set_target_properties(hilsim_motor_fmu PROPERTIES OUTPUT_NAME hilsim_motor PREFIX ""
                      LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fmu)
target_link_options(hilsim_motor_fmu PRIVATE
                    -Wl,--version-script=${CMAKE_SOURCE_DIR}/src/fmi/fmu/exports.map)
if(NOT HS_SANITIZE AND NOT HS_FUZZ)
  target_link_options(hilsim_motor_fmu PRIVATE -Wl,--no-undefined)
endif()
target_link_libraries(hilsim_motor_fmu PRIVATE m)
# The same binary for aarch64-linux, packed beside it (FMI 3), when Debian's
# cross compiler and C library (gcc-aarch64-linux-gnu, libc6-dev-arm64-cross)
# are installed; without them the FMU
# holds x86_64-linux alone.
find_program(HS_AARCH64_CC aarch64-linux-gnu-gcc)
find_file(HS_AARCH64_LIBC stdio.h PATHS /usr/aarch64-linux-gnu/include NO_DEFAULT_PATH)
if(HS_AARCH64_CC AND HS_AARCH64_LIBC AND NOT HS_SANITIZE AND NOT HS_FUZZ)
  set(HS_FMU_ARM64 ${CMAKE_BINARY_DIR}/fmu/aarch64-linux/hilsim_motor.so)
  list(TRANSFORM HS_FMU_SOURCES PREPEND ${CMAKE_SOURCE_DIR}/ OUTPUT_VARIABLE HS_FMU_SOURCES_ABS)
  add_custom_command(OUTPUT ${HS_FMU_ARM64}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/fmu/aarch64-linux
    COMMAND ${HS_AARCH64_CC} -std=c11 -O2 -fPIC -shared -ffp-contract=off -D_GNU_SOURCE
            -I${CMAKE_SOURCE_DIR}/include -I${CMAKE_SOURCE_DIR}/src/util
            ${HS_FMU_SOURCES_ABS}
            -Wl,--version-script=${CMAKE_SOURCE_DIR}/src/fmi/fmu/exports.map -Wl,--no-undefined
            -lm -o ${HS_FMU_ARM64}
    DEPENDS ${HS_FMU_SOURCES_ABS} COMMENT "The motor FMU's binary for aarch64-linux")
  add_custom_target(hilsim_motor_fmu_aarch64 ALL DEPENDS ${HS_FMU_ARM64})
  install(FILES ${HS_FMU_ARM64} DESTINATION ${CMAKE_INSTALL_LIBDIR}/hilsim/aarch64-linux)
endif()
install(TARGETS hilsim_motor_fmu LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/hilsim)
# The tree's own programs and tests link the static libraries, which also
# give them the internal (hidden) symbols the white-box tests call.
add_library(hilsim ALIAS hilsim_static)

# An imported FMU's binary runs in this helper (src/fmi/hs_fmu_host.h),
# found beside the library or in libexec/hilsim when installed.
add_executable(hilsim_fmu_host src/fmi/hilsim_fmu_host.c)
set_target_properties(hilsim_fmu_host PROPERTIES OUTPUT_NAME hilsim-fmu-host)
target_link_libraries(hilsim_fmu_host PRIVATE hilsim_fmi_static)
install(TARGETS hilsim_fmu_host DESTINATION ${CMAKE_INSTALL_LIBEXECDIR}/hilsim)

add_executable(hilsim_ecu ecu/hilsim_ecu.c ecu/ecu_port_wire.c ecu/ecu_port_can.c)
set_target_properties(hilsim_ecu PROPERTIES OUTPUT_NAME hilsim-ecu)
target_compile_definitions(hilsim_ecu PRIVATE HS_VERSION_STRING="${PROJECT_VERSION}")
target_link_libraries(hilsim_ecu PRIVATE hilsim_can_static)

if(HS_WEB)
# ... and the core with every part, for the command line and the tests
add_library(hilsim_all INTERFACE)
target_link_libraries(hilsim_all INTERFACE hilsim_can_static hilsim_pil_static hilsim_ident_static
                      hilsim_fmi_static hilsim_campaign_static hilsim_web_static hilsim_static)
add_executable(hilsim_cli
  src/cli/main.c
  src/cli/cli_common.c
  src/cli/cli_rt.c
  src/cli/cli_loop.c
  src/cli/cmd_campaign.c
  src/cli/cli_campaign_report.c
  src/cli/cmd_pil.c
  src/cli/cmd_sim.c
  src/cli/cmd_latency.c
  src/cli/cmd_run.c
  src/cli/cmd_demo.c
  src/cli/cmd_replay.c
  src/cli/cmd_test.c
  src/cli/cmd_identify.c
  src/cli/cmd_excite.c
  src/cli/cmd_fmu.c
  src/cli/cli_plant.c
  src/cli/cli_web.c)
set_target_properties(hilsim_cli PROPERTIES OUTPUT_NAME hilsim)
# hilsim demo --link can: finds the example matrix in the source tree, or installed
target_compile_definitions(hilsim_cli PRIVATE HS_SOURCE_EXAMPLES="${CMAKE_SOURCE_DIR}/examples"
                           HS_VERSION_STRING="${PROJECT_VERSION}")
target_compile_definitions(hilsim_cli PRIVATE HS_INSTALL_LIBDIR="${CMAKE_INSTALL_LIBDIR}")
add_dependencies(hilsim_cli hilsim_motor_fmu)
install(FILES examples/can/motor.dbc examples/can/motor-map.ini DESTINATION share/hilsim/can)
install(FILES examples/fmi/motor-map.ini DESTINATION share/hilsim/fmi)
target_link_libraries(hilsim_cli PRIVATE hilsim_all)
install(TARGETS hilsim_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

add_executable(bench_link bench/bench_link.c)
target_link_libraries(bench_link PRIVATE hilsim)
add_executable(bench_inproc bench/bench_inproc.c)
target_link_libraries(bench_inproc PRIVATE hilsim)
add_executable(bench_step bench/bench_step.c)
target_link_libraries(bench_step PRIVATE hilsim)
# float32 against double for offline banks: the same zoh update, vectorised
add_executable(bench_float32 bench/bench_float32.c)
target_link_libraries(bench_float32 PRIVATE hilsim m)
set_source_files_properties(bench/bench_float32.c PROPERTIES COMPILE_OPTIONS "-O3;-fno-trapping-math")
add_executable(bench_fmu bench/bench_fmu.c)
target_link_libraries(bench_fmu PRIVATE hilsim_fmi_static)

# ---- the PIL firmware (firmware/, its own CMake project for the target) ----
# Built with Debian's arm-none-eabi toolchain into build/firmware/hilsim-fw.elf,
# where `hilsim pil` finds it; the sanitizer flags of this build never reach it.
option(HS_FIRMWARE "Build the STM32F405 firmware for PIL (needs gcc-arm-none-eabi)" ON)
if(HS_FIRMWARE)
  find_program(HS_ARM_GCC arm-none-eabi-gcc REQUIRED)
  include(ExternalProject)
  include(GNUInstallDirs)
  ExternalProject_Add(firmware
    SOURCE_DIR ${CMAKE_SOURCE_DIR}/firmware
    BINARY_DIR ${CMAKE_BINARY_DIR}/firmware
    CMAKE_ARGS -DCMAKE_TOOLCHAIN_FILE=${CMAKE_SOURCE_DIR}/firmware/cmake/arm-none-eabi.cmake
               -DCMAKE_BUILD_TYPE=Release
    INSTALL_COMMAND ""
    BUILD_ALWAYS ON
    USES_TERMINAL_BUILD ON)
  if(TARGET hilsim_cli)
    add_dependencies(hilsim_cli firmware)
  endif()
  install(FILES ${CMAKE_BINARY_DIR}/firmware/hilsim-fw.elf DESTINATION ${CMAKE_INSTALL_DATADIR}/hilsim)
endif()

# ---- install: libraries, headers, pkg-config, a CMake package ----
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
list(TRANSFORM HS_LIBRARIES APPEND _shared OUTPUT_VARIABLE HS_SHARED)
list(TRANSFORM HS_LIBRARIES APPEND _static OUTPUT_VARIABLE HS_STATIC)
install(TARGETS ${HS_SHARED} ${HS_STATIC} EXPORT hilsim-targets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS hilsim_ecu RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/hilsim DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT hilsim-targets NAMESPACE hilsim:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/hilsim)
configure_package_config_file(cmake/hilsim-config.cmake.in
  ${CMAKE_BINARY_DIR}/hilsim-config.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/hilsim)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/hilsim-config-version.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/hilsim-config.cmake ${CMAKE_BINARY_DIR}/hilsim-config-version.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/hilsim)
file(RELATIVE_PATH HS_PC_UP "/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/")
string(REGEX REPLACE "/$" "" HS_PC_UP "${HS_PC_UP}")
list(TRANSFORM HS_LIBRARIES REPLACE "_" "-" OUTPUT_VARIABLE HS_PCS)
foreach(pc ${HS_PCS})
  configure_file(cmake/${pc}.pc.in ${CMAKE_BINARY_DIR}/${pc}.pc @ONLY)
  install(FILES ${CMAKE_BINARY_DIR}/${pc}.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
endforeach()

if(HS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# The plant's step loop is written to be vectorised; -O3 lets gcc do it.
# -fno-trapping-math lets it evaluate both sides of a select (the code never
# reads the floating-point exception flags).
set_source_files_properties(src/plant/hs_plant.c PROPERTIES COMPILE_OPTIONS "-O3;-fno-trapping-math")
