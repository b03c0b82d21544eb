# Prints the firmware's flash and RAM use (cmake -P; ELF, SIZE given).
execute_process(COMMAND ${SIZE} -B ${ELF} OUTPUT_VARIABLE out RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${SIZE} ${ELF} failed")
endif()
string(REGEX MATCH "\n *([0-9]+)[ \t]+([0-9]+)[ \t]+([0-9]+)" _ "${out}")
math(EXPR flash "${CMAKE_MATCH_1} + ${CMAKE_MATCH_2}")
math(EXPR ram "${CMAKE_MATCH_2} + ${CMAKE_MATCH_3}")
math(EXPR flash_pm "${flash} * 1000 / 1048576")
math(EXPR ram_pm "${ram} * 1000 / 131072")
message(STATUS "hilsim-fw size: flash ${flash} B of 1048576 (${flash_pm} per mille), "
               "RAM ${ram} B of 131072 (${ram_pm} per mille) + 1024 B parameter block + stack")
