# Cross toolchain: Debian's aarch64-linux-gnu GCC (crossbuild-essential-arm64)
# building for a 64-bit Arm Linux board. See docs/cross-build.md.
#
# Two layouts are supported:
#  - Debian multiarch (the default, what .ci/aarch64.sh uses): the arm64 -dev
#    packages are installed beside the build machine's own with
#    `dpkg --add-architecture arm64`, so headers live in /usr/include (plus
#    /usr/include/aarch64-linux-gnu) and libraries, CMake package files and
#    .pc files in /usr/lib/aarch64-linux-gnu.
#  - A sysroot (a copy of the board's root file system, or a debootstrap of
#    it): pass -DHANDCAP_AARCH64_SYSROOT=/path or set the environment variable
#    of the same name. Everything is then looked up inside it.
#
# No -march/-mcpu here: the binaries run on any ARMv8-A core; the SIMD kernels
# choose NEON/SVE at run time (Highway dynamic dispatch).

set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)

set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)

if(NOT DEFINED HANDCAP_AARCH64_SYSROOT AND DEFINED ENV{HANDCAP_AARCH64_SYSROOT})
  set(HANDCAP_AARCH64_SYSROOT "$ENV{HANDCAP_AARCH64_SYSROOT}")
endif()
# try_compile projects re-read this file; hand the sysroot choice on to them.
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES HANDCAP_AARCH64_SYSROOT)

if(HANDCAP_AARCH64_SYSROOT)
  set(CMAKE_SYSROOT "${HANDCAP_AARCH64_SYSROOT}")
  set(CMAKE_FIND_ROOT_PATH "${HANDCAP_AARCH64_SYSROOT}")
  set(ENV{PKG_CONFIG_SYSROOT_DIR} "${HANDCAP_AARCH64_SYSROOT}")
  set(_handcap_pc_root "${HANDCAP_AARCH64_SYSROOT}")
else()
  # Multiarch: the target's files are in the build machine's own /usr, told
  # apart by the aarch64-linux-gnu library directory.
  set(CMAKE_FIND_ROOT_PATH /)
  set(_handcap_pc_root "")
endif()

# pkg-config (libcamera) must read the arm64 .pc files only, never the build
# machine's x86_64 ones.
set(ENV{PKG_CONFIG_LIBDIR}
    "${_handcap_pc_root}/usr/lib/aarch64-linux-gnu/pkgconfig:${_handcap_pc_root}/usr/share/pkgconfig")
set(ENV{PKG_CONFIG_PATH} "")

# Programs (pkg-config, qemu) come from the build machine; libraries, headers
# and CMake package files from the target only.
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)

# ctest (and gtest_discover_tests, DISCOVERY_MODE PRE_TEST) run the test
# binaries through user-mode QEMU when it is installed (Debian: qemu-user).
# Multiarch: plain `qemu-aarch64 prog` uses the arm64 loader at
# /lib/ld-linux-aarch64.so.1 (libc6:arm64). Do NOT add `-L /usr/aarch64-linux-gnu`:
# that mixes the cross-compiler's libc copy with the multiarch libraries and
# hangs every program that starts a thread.
find_program(HANDCAP_QEMU_AARCH64 qemu-aarch64)
if(HANDCAP_QEMU_AARCH64)
  if(HANDCAP_AARCH64_SYSROOT)
    set(CMAKE_CROSSCOMPILING_EMULATOR "${HANDCAP_QEMU_AARCH64};-L;${HANDCAP_AARCH64_SYSROOT}")
  else()
    set(CMAKE_CROSSCOMPILING_EMULATOR "${HANDCAP_QEMU_AARCH64}")
  endif()
endif()
