#!/usr/bin/env bash
# CI job: cross-compile handcap for aarch64 and run the unit tests under
# user-mode QEMU (see docs/cross-build.md).
#
# Runs as root on a fresh Debian 12 amd64 machine with only Debian's archive
# reachable. The arm64 -dev packages cannot be installed beside the amd64 ones
# the native build uses (libopencv-dev:arm64 would remove ~30 amd64 packages),
# so everything happens in a throw-away bookworm chroot made with mmdebstrap:
#   1. chroot: amd64 base + arm64 foreign architecture, the cross compiler,
#      cmake/ninja/pkg-config/qemu-user and the arm64 builds of every
#      architecture-specific package of .ci/packages.txt;
#   2. the repository is bind-mounted at /src; `cmake --preset aarch64`
#      (toolchains/aarch64-linux-gnu.cmake), build everything;
#   3. the Highway targets compiled in and the ones QEMU's CPU offers are
#      printed, then `ctest --preset aarch64` runs every unit test through
#      qemu-aarch64 (CMAKE_CROSSCOMPILING_EMULATOR; test discovery too);
#   4. the SIMD-vs-scalar kernel tests run again on three more CPU models
#      (QEMU_CPU): NEON only, SVE2 with 128-bit and SVE with 256-bit vectors,
#      so every Highway target compiled in is the one dispatched once.
# Nothing is cached between runs. Environment knobs (for developers):
#   HANDCAP_ARM64_ROOT    chroot folder (default /var/tmp/handcap-arm64-root)
#   HANDCAP_ARM64_REUSE=1 keep an existing chroot instead of making a new one
#   HANDCAP_DEBIAN_MIRROR Debian mirror (default: the one this machine's apt
#                         sources name, else http://deb.debian.org/debian)
#   HANDCAP_CTEST_ARGS    extra ctest arguments (e.g. "-LE slow" for a subset)
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)
root=${HANDCAP_ARM64_ROOT:-/var/tmp/handcap-arm64-root}
# The archive CI can reach is the one its apt sources name (deb822 "URIs:"
# or one-line "deb URI suite" entries): the first URI ending in /debian and
# the first ending in /debian-security.
host_apt_uri() { # host_apt_uri SUFFIX
  cat /etc/apt/sources.list /etc/apt/sources.list.d/*.sources /etc/apt/sources.list.d/*.list 2>/dev/null |
    sed -n -e 's/^URIs:[[:space:]]*//p' -e 's/^deb[[:space:]]\+\(\[[^]]*\][[:space:]]\+\)\?\([^[:space:]]*\).*/\2/p' |
    tr ' ' '\n' | grep -m1 -E "$1/?\$" | sed 's:/$::' || true
}
mirror=${HANDCAP_DEBIAN_MIRROR:-$(host_apt_uri /debian)}
mirror=${mirror:-http://deb.debian.org/debian}
security_mirror=${HANDCAP_DEBIAN_SECURITY_MIRROR:-$(host_apt_uri /debian-security)}
security_mirror=${security_mirror:-http://deb.debian.org/debian-security}
export DEBIAN_FRONTEND=noninteractive

# Each step's wall time and the CPU time (user+sys) of the processes it ran:
# on a loaded machine the wall time says little, CPU time / cores is what a
# dedicated CI machine needs.
clk_tck=$(getconf CLK_TCK)
cpu_ticks() { # this shell's and its waited-for children's user+sys, in ticks
  local -a st
  read -ra st </proc/$$/stat
  echo $((st[13] + st[14] + st[15] + st[16]))
}
job_start=$SECONDS
job_ticks=$(cpu_ticks)
step_start=$job_start
step_ticks=$job_ticks
declare -a timings=()
step() { # step NAME: closes the previous step's clock, announces the next
  local now=$SECONDS ticks
  ticks=$(cpu_ticks)
  if [[ -n ${current_step:-} ]]; then
    timings+=("$(printf '%-62s %5d s wall %6d s cpu' "$current_step" $((now - step_start)) $(((ticks - step_ticks) / clk_tck)))")
  fi
  current_step=$1
  step_start=$now
  step_ticks=$ticks
  [[ -n $1 ]] && echo "== aarch64: $1 ($(date -u +%H:%M:%S))"
  return 0
}
summary() {
  step ""
  timings+=("$(printf '%-62s %5d s wall %6d s cpu' total $((SECONDS - job_start)) $((($(cpu_ticks) - job_ticks) / clk_tck)))")
  echo "== aarch64: timings ($(nproc) cores; load average now: $(cut -d' ' -f1-3 /proc/loadavg))"
  printf '   %s\n' "${timings[@]}"
}

# Every mount under the chroot is undone on any exit (failure, Ctrl-C, kill
# with TERM), so a failed run leaves no mount behind; the same sweep at the
# start removes what a run killed with KILL left.
umount_all_under_root() {
  local m
  # mountinfo field 5 is the mount point (spaces as \040); deepest first.
  while read -r m; do umount -l "$m" 2>/dev/null || true; done < <(
    awk -v r="$root" '$5 == r || index($5, r "/") == 1 {print $5}' /proc/self/mountinfo | sort -r)
}
cleanup() {
  local rc=$?
  trap - EXIT INT TERM
  if ((rc != 0)); then
    local failed=${current_step:-?}
    step ""
    echo "== aarch64: FAILED (exit $rc) in step: $failed" >&2
    ((${#timings[@]})) && printf '   %s\n' "${timings[@]}" >&2
  fi
  umount_all_under_root
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM
mount_in_root() { # mount_in_root TARGET MOUNT-ARGS...
  mkdir -p "$root$1"
  mount "${@:2}" "$root$1"
}

# --- host tools -----------------------------------------------------------
step "host: install mmdebstrap"
if ! command -v mmdebstrap >/dev/null; then
  apt-get update -qq
  apt-get install -y -qq mmdebstrap >/dev/null
fi
# apt-cache below needs package lists (.ci/run's apt-get update made them).
if ! apt-cache show --no-all-versions cmake >/dev/null 2>&1; then apt-get update -qq; fi

# --- package list -----------------------------------------------------------
# Build tools of .ci/packages.txt run on the build machine (amd64; flatc and
# the header-only FlatBuffers runtime it generates code for too); every
# other package is a library the target links: take its arm64 build, except
# Architecture: all packages (header-only: Eigen, nlohmann-json, CLI11), which
# serve both architectures as they are.
host_tools_regex='^(build-essential|cmake|ninja-build|pkg-config|pkgconf|ccache|clang(-[0-9]+)?|lld(-[0-9]+)?|llvm(-[0-9]+)?|flatbuffers-compiler|libflatbuffers-dev)$'
packages=(crossbuild-essential-arm64 cmake ninja-build pkg-config qemu-user libc6:arm64 flatbuffers-compiler libflatbuffers-dev)
libraries=()
# The Python module is not cross-built (CMakeLists.txt) and the MQTT check runs
# native only (tests/CMakeLists.txt): their packages stay out.
native_only_regex='^(python3-(dev|numpy|pybind11|pytest)|mosquitto|mosquitto-clients)$'
for pkg in $(sed 's/#.*//' .ci/packages.txt); do
  [[ $pkg =~ $host_tools_regex || $pkg =~ $native_only_regex ]] || libraries+=("$pkg")
done
# One apt-cache call for all (it is slow per call): "package architecture" lines.
declare -A arch_of=()
while read -r pkg arch; do arch_of[$pkg]=$arch; done < <(
  apt-cache show --no-all-versions "${libraries[@]}" |
    awk '/^Package: /{p=$2} /^Architecture: /{print p, $2}')
for pkg in "${libraries[@]}"; do
  case ${arch_of[$pkg]:-} in
    "") echo "aarch64.sh: package '$pkg' of .ci/packages.txt is not in the archive" >&2; exit 1 ;;
    all) packages+=("$pkg") ;;
    *) packages+=("$pkg:arm64") ;;
  esac
done
echo "   chroot packages: ${packages[*]}"

# --- chroot -----------------------------------------------------------------
if [[ ${HANDCAP_ARM64_REUSE:-0} == 1 && -x $root/usr/bin/aarch64-linux-gnu-g++ ]]; then
  step "chroot: reuse $root"
else
  step "chroot: mmdebstrap bookworm amd64+arm64 into $root"
  echo "   from $mirror and $security_mirror"
  # --one-file-system: never reach through a mount left over from a killed run.
  if [[ -e $root ]]; then
    umount_all_under_root
    rm -rf --one-file-system "$root"
  fi
  # force-unsafe-io: no fsync per unpacked file (a throw-away chroot).
  mmdebstrap --variant=apt --architectures=amd64,arm64 --format=directory \
    --aptopt='APT::Install-Recommends "false"' --dpkgopt=force-unsafe-io \
    --include="$(IFS=,; echo "${packages[*]}")" \
    bookworm "$root" \
    "deb $mirror bookworm main" \
    "deb $mirror bookworm-updates main" \
    "deb $security_mirror bookworm-security main" </dev/null
fi

# mmdebstrap writes no /etc/hosts and the network tests resolve "localhost":
# the chroot resolves names as the build machine (and its native test run) does.
cp /etc/hosts "$root/etc/hosts"

step "chroot: mount /proc, /sys, /dev/shm, /tmp, repo at /src"
umount_all_under_root  # a reused chroot may still carry a killed run's mounts
mount_in_root /proc -t proc proc
# XNNPACK's cpuinfo reads /sys/devices/system/cpu/{possible,present}; without
# them xnn_initialize fails and no network runs.
mount_in_root /sys -t sysfs -o ro sysfs
mount_in_root /dev/shm -t tmpfs tmpfs
mount_in_root /tmp -t tmpfs tmpfs
mount_in_root /src --bind "$repo"
in_root() { chroot "$root" /usr/bin/env -i PATH=/usr/sbin:/usr/bin:/sbin:/bin HOME=/root LANG=C.UTF-8 "$@"; }

# --- configure, build -------------------------------------------------------
step "configure: cmake --preset aarch64"
in_root sh -c 'cd /src && cmake --preset aarch64 --fresh'

step "build: cmake --build --preset aarch64"
in_root sh -c "cd /src && cmake --build --preset aarch64 -j $(nproc)"

# --- what a board needs -----------------------------------------------------
step "deploy: runtime packages of the built program"
in_root bash -c '
  set -euo pipefail
  cd /src/build/aarch64
  files=(handcap)
  [[ -f libhandcap_video.so ]] && files+=(libhandcap_video.so)
  ls -l "${files[@]}" | sed "s/^/   /"
  for f in "${files[@]}"; do aarch64-linux-gnu-readelf -d "$f" | sed -n "s/.*(NEEDED).*\[\(.*\)\]/\1/p"; done |
    sort -u | while read -r lib; do
      # "pkg:arm64: /path"; the arm64 (multiarch) owner, not the *-arm64-cross copy
      owner=$(dpkg -S "*/aarch64-linux-gnu/$lib" 2>/dev/null | grep -m1 ":arm64:" || true)
      echo "${owner%%:*}" | grep . || echo "unknown($lib)"
    done | sort -u | tr "\n" " " | sed "s/^/   runtime packages (apt install on the board): /"
  echo'

# --- Highway dispatch under QEMU -------------------------------------------
step "check: Highway targets under qemu-aarch64"
cat >"$root/tmp/hwy_targets.cpp" <<'EOF'
// Prints the Highway targets compiled into a dynamic-dispatch build (the
// same HWY_TARGETS the kernels use) and the ones the CPU supports.
#include <cstdio>
#include <hwy/targets.h>
int main() {
  std::printf("compiled:");
  for (int64_t t = HWY_TARGETS; t != 0; t &= t - 1) std::printf(" %s", hwy::TargetName(t & -t));
  std::printf("\nsupported and compiled:");
  for (int64_t t : hwy::SupportedAndGeneratedTargets()) std::printf(" %s", hwy::TargetName(t));
  std::printf("\n");
  return 0;
}
EOF
in_root aarch64-linux-gnu-g++ -std=c++20 -O2 /tmp/hwy_targets.cpp -o /tmp/hwy_targets -lhwy
# QEMU's default CPU `max` has SVE2 with 512-bit vectors; Highway's SVE2_128
# and SVE_256 targets need exactly 128- and 256-bit vectors.
simd_cpus=(cortex-a72 max,sve-default-vector-length=16 max,sve-default-vector-length=32)
for cpu in max "${simd_cpus[@]}"; do
  echo "   QEMU_CPU=$cpu:"; in_root env QEMU_CPU="$cpu" qemu-aarch64 /tmp/hwy_targets | sed 's/^/     /'
done

# --- tests --------------------------------------------------------------------
step "test: ctest --preset aarch64 under qemu-aarch64 (CPU max)"
# shellcheck disable=SC2086  # HANDCAP_CTEST_ARGS is a list of words by design
in_root sh -c "cd /src && ctest --preset aarch64 ${HANDCAP_CTEST_ARGS:-}"

# The SIMD-vs-scalar tests again on CPUs whose best Highway target differs:
# NEON only (Cortex-A72, a Raspberry Pi 4), SVE2 at 128 bits (SVE2_128, as
# Neoverse N2 or Cortex-A710), SVE at 256 bits (SVE_256, as Neoverse V1).
# KernelsEdges.* also loop over every target the CPU supports.
simd_tests='^(KernelsEdges|KernelsEdgesExtractor|EdgeSearchKernel|LabelRaster)\.'
for cpu in "${simd_cpus[@]}"; do
  step "test: SIMD kernel tests, QEMU_CPU=$cpu"
  in_root env QEMU_CPU="$cpu" sh -c "cd /src && ctest --preset aarch64 -R '$simd_tests'"
done

summary
