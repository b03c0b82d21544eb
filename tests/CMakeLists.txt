pkg_check_modules(CMOCKA REQUIRED IMPORTED_TARGET cmocka)

function(hs_test name)
  add_executable(${name} ${name}.c)
  target_link_libraries(${name} PRIVATE hilsim_all PkgConfig::CMOCKA)
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE HS_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_test(NAME ${name} COMMAND ${name})
endfunction()

hs_test(test_solver)
# the oracle for backward Euler's 3 x 3 solve
target_link_libraries(test_solver PRIVATE PkgConfig::LAPACKE)
hs_test(test_datasheet)
hs_test(test_encoder)
hs_test(test_friction)
hs_test(test_thermal)
hs_test(test_driver)
hs_test(test_duty)
hs_test(test_config)
hs_test(test_engine)
hs_test(test_ring_stats)
hs_test(test_proto)
hs_test(test_link)
hs_test(test_endpoint)
hs_test(test_can_endpoint)
hs_test(test_record)
hs_test(test_plant_file)
target_link_libraries(test_record PRIVATE ZLIB::ZLIB)
hs_test(test_scenario)
target_compile_definitions(test_scenario PRIVATE HS_ECU_EXE="$<TARGET_FILE:hilsim_ecu>")
add_dependencies(test_scenario hilsim_ecu)
hs_test(test_ident)
hs_test(test_ctl)
hs_test(test_campaign)
hs_test(test_campaign_run)
hs_test(test_session)
hs_test(test_bench)
hs_test(test_dbc)
hs_test(test_ws)

# Friction events against SciPy's event-located reference (tests/plant)
add_test(NAME thermal_reference COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/plant/test_thermal_reference.sh
         $<TARGET_FILE:hilsim_cli> ${CMAKE_SOURCE_DIR})
add_test(NAME driver_reference COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/plant/test_driver_reference.sh
         $<TARGET_FILE:hilsim_cli> ${CMAKE_SOURCE_DIR})
add_test(NAME friction_events COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/plant/test_friction_events.sh
         $<TARGET_FILE:hilsim_cli> ${CMAKE_SOURCE_DIR})

# Command-line behaviour, run against the built binary.
add_test(NAME cli_sim COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_cli_sim.sh
         $<TARGET_FILE:hilsim_cli> ${CMAKE_SOURCE_DIR})
add_test(NAME cli_rt COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_cli_rt.sh
         $<TARGET_FILE:hilsim_cli>)
add_test(NAME cli_hil COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_cli_hil.sh
         $<TARGET_FILE:hilsim_cli> $<TARGET_FILE:hilsim_ecu>)

# The fuzz targets. Every input in each corpus is replayed in the normal
# suite (and under ASan+UBSan in CI); the fuzzers themselves build with
# cmake -DHS_FUZZ=ON -DCMAKE_C_COMPILER=clang.
function(hs_fuzz target corpus)
  add_executable(${target}_replay fuzz/replay.c fuzz/${target}.c)
  target_link_libraries(${target}_replay PRIVATE hilsim_all)
  target_include_directories(${target}_replay PRIVATE ${CMAKE_SOURCE_DIR}/src)
  add_test(NAME ${target}_corpus_replay
           COMMAND ${target}_replay ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/${corpus})
  if(HS_FUZZ)
    add_executable(${target} fuzz/${target}.c)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
    target_link_libraries(${target} PRIVATE hilsim_all)
    target_include_directories(${target} PRIVATE ${CMAKE_SOURCE_DIR}/src)
  endif()
endfunction()
hs_fuzz(fuzz_proto corpus)
hs_fuzz(fuzz_config corpus-config)
hs_fuzz(fuzz_scenario corpus-scenario)
hs_fuzz(fuzz_dbc corpus-dbc)
hs_fuzz(fuzz_record corpus-record)
hs_fuzz(fuzz_link corpus-link)
hs_fuzz(fuzz_plan corpus-plan)
hs_fuzz(fuzz_canmap corpus-canmap)
hs_fuzz(fuzz_ws corpus-ws)
add_test(NAME cli_scenarios COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_cli_scenarios.sh
         $<TARGET_FILE:hilsim_cli> $<TARGET_FILE:hilsim_ecu> ${CMAKE_SOURCE_DIR})
add_test(NAME cli_ident COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_cli_ident.sh
         $<TARGET_FILE:hilsim_cli>)
add_test(NAME ident_roundtrip COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/ident/test_ident_roundtrip.sh
         $<TARGET_FILE:hilsim_cli> ${CMAKE_SOURCE_DIR})
add_test(NAME ident_reference COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/ident/test_ident_reference.sh
         $<TARGET_FILE:hilsim_cli> ${CMAKE_SOURCE_DIR})

# The deterministic paths' outputs, byte for byte, against the baseline in
# tests/golden (lockstep examples, sim, a lockstep session and its replay,
# the FMU plant; the CAN session inside can_uml's User-Mode Linux).
add_test(NAME behaviour_golden COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/golden/check.sh
         ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})

# Every public header alone, as C11 and as C++17.
add_test(NAME headers_compile_alone COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/headers/test_headers.sh
         ${CMAKE_SOURCE_DIR})
# The wire core, freestanding, for a Cortex-M4.
add_test(NAME wire_core_cortex_m4 COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/wire/test_wire_freestanding.sh
         ${CMAKE_SOURCE_DIR})
# The layer check every build runs, made to fail on a copy of the tree.
add_test(NAME layers COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/layers/test_layers.sh ${CMAKE_SOURCE_DIR})
# The installed libraries, as a consumer builds against them. Not in the
# sanitizer build: its libraries need the sanitizer runtimes in every consumer.
if(NOT HS_SANITIZE)
  add_test(NAME install_and_consume COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/install/test_install.sh
           ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})
endif()

# Tests that run the real-time engine or a real-time closed loop share the
# two CPUs badly with each other: ctest -j runs them one at a time.
set_tests_properties(cli_rt cli_hil cli_scenarios PROPERTIES RESOURCE_LOCK realtime_cpu)
add_test(NAME cli_demo COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_cli_demo.sh
         $<TARGET_FILE:hilsim_cli> ${CMAKE_SOURCE_DIR})
set_tests_properties(cli_demo PROPERTIES RESOURCE_LOCK realtime_cpu)

# ECU plugins for the plugin-ABI tests (built as shared objects, dlopen-ed).
foreach(p ecu_p ecu_bad_abi ecu_no_symbol ecu_nan ecu_misbehave)
  add_library(${p} MODULE plugins/${p}.c)
  target_include_directories(${p} PRIVATE ${CMAKE_SOURCE_DIR}/include)
  set_target_properties(${p} PROPERTIES PREFIX "" C_VISIBILITY_PRESET hidden)
  add_dependencies(test_scenario ${p})
endforeach()
target_compile_definitions(test_scenario PRIVATE
  HS_PLUGIN_P="$<TARGET_FILE:ecu_p>" HS_PLUGIN_BAD_ABI="$<TARGET_FILE:ecu_bad_abi>"
  HS_PLUGIN_NO_SYMBOL="$<TARGET_FILE:ecu_no_symbol>" HS_PLUGIN_NAN="$<TARGET_FILE:ecu_nan>")

# FMI (tests/fmi): the foreign two-mass FMU, written against FMI 3 directly,
# and two broken builds of it (no fmi3DoStep; a crash in instantiate),
# each packed as an FMU the way the reference FMUs are (cmake -E tar, zip).
set(HS_FMI_TEST ${CMAKE_BINARY_DIR}/fmi-test)
foreach(v twomass twomass_nodostep twomass_crash)
  add_library(${v} MODULE fmi/twomass/twomass.c)
  set_target_properties(${v} PROPERTIES PREFIX "" OUTPUT_NAME twomass
                        LIBRARY_OUTPUT_DIRECTORY ${HS_FMI_TEST}/${v}/binaries/x86_64-linux)
  target_link_libraries(${v} PRIVATE m)
  add_custom_command(TARGET ${v} POST_BUILD
    COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/fmi/twomass/modelDescription.xml
            ${HS_FMI_TEST}/${v}/modelDescription.xml
    COMMAND ${CMAKE_COMMAND} -E chdir ${HS_FMI_TEST}/${v}
            ${CMAKE_COMMAND} -E tar cf ${HS_FMI_TEST}/${v}.fmu --format=zip
            modelDescription.xml binaries)
endforeach()
target_compile_definitions(twomass_nodostep PRIVATE TWOMASS_NO_DOSTEP)
target_compile_definitions(twomass_crash PRIVATE TWOMASS_CRASH)
# a real SIGSEGV in the sanitizer build too (UBSan would report the NULL
# store first and end the process itself)
target_compile_options(twomass_crash PRIVATE -fno-sanitize=all)
add_test(NAME fmi COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/fmi/test_fmi.sh
         $<TARGET_FILE:hilsim_cli> $<TARGET_FILE:hilsim_ecu> ${HS_FMI_TEST} ${CMAKE_SOURCE_DIR})
set_tests_properties(fmi PROPERTIES RESOURCE_LOCK realtime_cpu TIMEOUT 300)
add_custom_target(fmi_test_fmus ALL DEPENDS twomass twomass_nodostep twomass_crash)

# PIL: the firmware in QEMU (tests/pil), one QEMU at a time, on the real-time CPU
add_test(NAME pil COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/pil/test_pil.sh
         $<TARGET_FILE:hilsim_cli> ${CMAKE_BINARY_DIR}/firmware ${CMAKE_SOURCE_DIR})
# alone: QEMU's emulated UART slows down when other tests take the CPU
set_tests_properties(pil PROPERTIES RUN_SERIAL TRUE TIMEOUT 300)
file(GLOB HS_EXAMPLE_SCENARIOS ${CMAKE_SOURCE_DIR}/examples/scenarios/*.ini)
# locked-rotor's current bound is one period of reply delay (lockstep):
# against the firmware it runs with a bound for PIL's timing (its script)
list(FILTER HS_EXAMPLE_SCENARIOS EXCLUDE REGEX "/locked-rotor\\.ini$")
# Every shipped scenario against the firmware (about 70 s: time-scaled;
# an inconclusive run, the host's, is retried: the script says so). In
# the normal build only: the ASan build runs tests/pil/test_pil.sh, the same
# code path, and the suite has to stay within its time.
if(NOT HS_SANITIZE)
  add_test(NAME pil_scenarios
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/pil/test_pil_scenarios.sh $<TARGET_FILE:hilsim_cli>
                   ${CMAKE_BINARY_DIR}/pil-scenarios ${HS_EXAMPLE_SCENARIOS})
  set_tests_properties(pil_scenarios PROPERTIES RUN_SERIAL TRUE TIMEOUT 400)
  add_test(NAME pil_locked_rotor
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/pil/test_pil_locked_rotor.sh
                   $<TARGET_FILE:hilsim_cli> ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/pil-locked-rotor)
  set_tests_properties(pil_locked_rotor PROPERTIES RUN_SERIAL TRUE TIMEOUT 120)
endif()

# Hostile folder names through test, demo and PIL (QEMU, gnuplot)
add_test(NAME cli_names COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_cli_names.sh
         $<TARGET_FILE:hilsim_cli> ${CMAKE_BINARY_DIR}/firmware ${CMAKE_SOURCE_DIR})
set_tests_properties(cli_names PROPERTIES RUN_SERIAL TRUE TIMEOUT 120)

# Campaigns through all three engines (GNU parallel, a one-node Slurm)
add_test(NAME campaign COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/campaign/test_campaign.sh
         $<TARGET_FILE:hilsim_cli> $<TARGET_FILE:ecu_misbehave> ${CMAKE_SOURCE_DIR})
set_tests_properties(campaign PROPERTIES RESOURCE_LOCK realtime_cpu TIMEOUT 300)

# CAN on a real kernel CAN stack: User-Mode Linux, booted once, runs
# tests/can/test_can.sh on vcan0 (closed loops, frame timing, an
# independent peer). Fails with UML's message when UML cannot start. In the
# normal build only: ASan cannot run inside UML (its guest address space
# ends at 0x7fc0000000, with no room for ASan's shadow: the sanitized
# hilsim exits at start there, tried); the codec and DBC tests (test_dbc,
# fuzz_dbc, python/tests/test_dbc.py) run under the sanitizers on the host.
if(NOT HS_SANITIZE)
  add_test(NAME can_uml COMMAND sh ${CMAKE_SOURCE_DIR}/scripts/uml-can.sh
           sh ${CMAKE_CURRENT_SOURCE_DIR}/can/test_can.sh ${CMAKE_BINARY_DIR})
  set_tests_properties(can_uml PROPERTIES RUN_SERIAL TRUE TIMEOUT 300)
endif()

# The web view (tests/web): python3-websockets reads the feed, raw sockets
# send bad input, Debian's chromium (through playwright-core, installed by
# scripts/install-web-test.sh) draws the page and presses its buttons.
add_test(NAME web COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/web/test_web.py
         $<TARGET_FILE_DIR:hilsim_cli> ${CMAKE_SOURCE_DIR})
set_tests_properties(web PROPERTIES RESOURCE_LOCK realtime_cpu TIMEOUT 300)

# The command blocks of README.md and docs/*.md marked runnable, as written
# (tests/docs). Not in the sanitizer build: the blocks are the user's, the
# programs they run are the same code the rest of the suite checks there.
if(NOT HS_SANITIZE)
  add_test(NAME doc_blocks COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/docs/test_doc_blocks.sh
           ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})
  set_tests_properties(doc_blocks PROPERTIES RESOURCE_LOCK realtime_cpu)
endif()
