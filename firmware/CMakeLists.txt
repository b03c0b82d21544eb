# hilsim-fw: the reference ECU as STM32F405 firmware (docs/pil.md).
#   cmake -S firmware -B build-fw -DCMAKE_TOOLCHAIN_FILE=firmware/cmake/arm-none-eabi.cmake
#   cmake --build build-fw           -> hilsim-fw.elf, its size printed
# HS_FW_TARGET: qemu (default; QEMU's netduinoplus2) or board (starts the
# HSE crystal and the PLL: a real STM32F4 board).
cmake_minimum_required(VERSION 3.16)
project(hilsim_fw VERSION 0.1.0 LANGUAGES C)

set(HS_FW_TARGET qemu CACHE STRING "qemu or board")
set_property(CACHE HS_FW_TARGET PROPERTY STRINGS qemu board)
set(CMAKE_C_STANDARD 11)
set(CMAKE_C_EXTENSIONS ON) # __asm__, designated ranges in the vector table
get_filename_component(HS_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/.. ABSOLUTE)

set(HS_FW_SOURCES
  src/startup.c
  src/board.c
  src/uart.c
  src/console.c
  src/tick.c
  src/profile.c
  src/main.c
  # the host's own sources, unchanged: the wire core and the float law
  ${HS_ROOT}/src/wire/hs_proto.c
  ${HS_ROOT}/src/wire/hs_cobs.c
  ${HS_ROOT}/src/wire/hs_crc32.c
  ${HS_ROOT}/src/wire/hs_ecu_params.c
  ${HS_ROOT}/src/ctl/hs_ctl_law_f.c)
string(TOUPPER ${HS_FW_TARGET} HS_FW_TARGET_UPPER)

# hilsim-fw.elf, and hilsim-fw-fault.elf: the same, faulting right after
# its banner (the test that a crashed firmware is a clear error)
foreach(fw hilsim-fw hilsim-fw-fault)
  add_executable(${fw} ${HS_FW_SOURCES})
  set_target_properties(${fw} PROPERTIES SUFFIX .elf)
  target_include_directories(${fw} PRIVATE ${HS_ROOT}/include src)
  # -Wdouble-promotion: not one double operation in the float32 build
  target_compile_options(${fw} PRIVATE -Os -g -ffunction-sections -fdata-sections
    -Wall -Wextra -Werror -Wshadow -Wdouble-promotion -Wno-override-init)
  target_compile_definitions(${fw} PRIVATE HS_FW_TARGET_${HS_FW_TARGET_UPPER}
    HS_FW_VERSION="${PROJECT_VERSION}"
    HS_FW_TARGET_NAME="$<IF:$<STREQUAL:${HS_FW_TARGET},qemu>,QEMU netduinoplus2,board>")
  target_link_options(${fw} PRIVATE -T${CMAKE_CURRENT_SOURCE_DIR}/stm32f405.ld
    -Wl,--gc-sections -Wl,-Map=${CMAKE_CURRENT_BINARY_DIR}/${fw}.map)
  target_link_libraries(${fw} PRIVATE m)
  set_target_properties(${fw} PROPERTIES LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/stm32f405.ld)
endforeach()
target_compile_definitions(hilsim-fw-fault PRIVATE HS_FW_TEST_FAULT)

# flash = text + data (the load image), RAM = data + bss (the parameter
# block's 1 KiB apart), against the STM32F405's 1 MiB and 128 KiB
add_custom_command(TARGET hilsim-fw POST_BUILD
  COMMAND ${CMAKE_COMMAND} -DELF=$<TARGET_FILE:hilsim-fw> -DSIZE=${CMAKE_SIZE}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/size.cmake
  VERBATIM)
