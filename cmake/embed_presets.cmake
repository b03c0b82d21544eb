# Writes OUT, a C file holding each preset .ini of IN as a string:
#   hs_preset_names[] = {"re30-48v", ...}, hs_preset_texts[] = {"...", ...}
string(REPLACE "|" ";" IN "${IN}") # CMakeLists.txt joins the files with '|'
set(names "")
set(texts "")
set(n 0)
foreach(f ${IN})
  get_filename_component(name ${f} NAME_WE)
  file(READ ${f} hex HEX)
  string(REGEX REPLACE "([0-9a-f][0-9a-f])" "0x\\1," bytes "${hex}")
  string(APPEND texts "static const char preset_${n}[] = {${bytes}0x00};\n")
  string(APPEND names "\"${name}\",")
  list(APPEND ptrs "preset_${n}")
  math(EXPR n "${n} + 1")
endforeach()
string(REPLACE ";" ", " ptrs_c "${ptrs}")
file(WRITE ${OUT}
"/* Generated from the presets folder by cmake/embed_presets.cmake. Do not edit. */
#include <stddef.h>
${texts}
const char *const hs_preset_names[] = {${names}};
const char *const hs_preset_texts[] = {${ptrs_c}};
const size_t hs_preset_n = ${n};
")
