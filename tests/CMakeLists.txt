pkg_check_modules(CMOCKA REQUIRED IMPORTED_TARGET cmocka)

function(hs_test name)
  add_executable(${name} ${name}.c)
  target_link_libraries(${name} PRIVATE hilsim PkgConfig::CMOCKA)
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
  add_test(NAME ${name} COMMAND ${name})
endfunction()

hs_test(test_solver)
hs_test(test_datasheet)
hs_test(test_encoder)
hs_test(test_friction)
hs_test(test_duty)
hs_test(test_config)
hs_test(test_engine)
hs_test(test_ring_stats)

# Command-line behaviour, run against the built binary.
add_test(NAME cli_sim COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_cli_sim.sh
         $<TARGET_FILE:hilsim_cli> ${CMAKE_SOURCE_DIR})
add_test(NAME cli_rt COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_cli_rt.sh
         $<TARGET_FILE:hilsim_cli>)
