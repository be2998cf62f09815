# Compiler settings shared by every handcap target (warnings, sanitizers).
# No -march=native: binaries must run on any CPU of the target architecture;
# SIMD kernels pick their instruction set at run time (Highway dynamic dispatch).
add_library(handcap_options INTERFACE)
target_compile_options(handcap_options INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wcast-align
  -Woverloaded-virtual -Wnull-dereference -Wimplicit-fallthrough)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  # GCC 12 reports false positives inside Eigen/std::array at -O3.
  target_compile_options(handcap_options INTERFACE -Wno-maybe-uninitialized -Wno-array-bounds -Wno-stringop-overflow -Wno-restrict)
endif()
if(HANDCAP_WERROR)
  target_compile_options(handcap_options INTERFACE -Werror)
endif()
if(HANDCAP_SANITIZE)
  string(REPLACE ";" "," _san "${HANDCAP_SANITIZE}")
  target_compile_options(handcap_options INTERFACE -fsanitize=${_san} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_link_options(handcap_options INTERFACE -fsanitize=${_san})
endif()

# Embed a data file (JSON shipped in the repo) into a C++ source as a byte array,
# so the installed binary needs nothing outside itself at run time.
function(handcap_embed_file OUT_CPP SYMBOL INPUT)
  file(READ "${INPUT}" _hex HEX)
  string(LENGTH "${_hex}" _len)
  math(EXPR _nbytes "${_len} / 2")
  string(REGEX REPLACE "([0-9a-f][0-9a-f])" "0x\\1," _bytes "${_hex}")
  file(WRITE "${OUT_CPP}.tmp"
    "// Generated from ${INPUT} by handcap_embed_file; do not edit.\n"
    "#include <cstddef>\n#include <string_view>\n"
    "namespace handcap::embedded {\n"
    "static const char ${SYMBOL}_bytes[] = {${_bytes} 0};\n"
    "std::string_view ${SYMBOL}() { return {${SYMBOL}_bytes, ${_nbytes}}; }\n"
    "}\n")
  configure_file("${OUT_CPP}.tmp" "${OUT_CPP}" COPYONLY)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${INPUT}")
endfunction()
