#!/usr/bin/env bash
# Fuzz smoke run: builds the libFuzzer targets of tests/fuzz (the `fuzz` preset,
# clang 14 with ASan + UBSan) and runs each for FUZZ_SECONDS seconds (default
# 30) from its seed corpus tests/fuzz/corpus/<target>/ and dictionary
# tests/fuzz/dict/<target>.dict. Exits non-zero when any target reports a
# finding (crash, sanitizer report, uncaught exception, leak, timeout, an
# allocation above FUZZ_MALLOC_MB, or a broken reader contract); the log and the
# input that triggered it are left in build/fuzz/fuzz-work/<target>/ (replay:
# build/fuzz/tests/fuzz/fuzz_<target> <input>).
#
#   bash .ci/fuzz.sh                          # 5 targets x 30 s, ~6-8 min with the build
#   FUZZ_SECONDS=600 bash .ci/fuzz.sh          # longer local run
#   FUZZ_TARGETS="pose_csv" bash .ci/fuzz.sh   # one target
set -euo pipefail
cd "$(dirname "$0")/.."
export DEBIAN_FRONTEND=noninteractive

seconds=${FUZZ_SECONDS:-30}
targets=${FUZZ_TARGETS:-"hand_json sequence_json pose_csv keypoint_csv grey_decoder"}
malloc_mb=${FUZZ_MALLOC_MB:-256}

# The build's own packages (as .ci/run installs them) and clang 14 with its
# sanitizer/libFuzzer runtimes, from Debian's archive, when missing.
need=()
for p in $(cat .ci/packages.txt) clang-14 libclang-rt-14-dev; do
  dpkg -s "$p" >/dev/null 2>&1 || need+=("$p")
done
if [ ${#need[@]} -gt 0 ]; then
  echo "== installing ${need[*]}"
  apt-get update && apt-get install -y "${need[@]}"
fi

echo "== configure and build the fuzz targets (preset fuzz)"
start=$(date +%s)
cmake --preset fuzz >/dev/null
cmake --build --preset fuzz --target handcap_fuzzers -j2
echo "   built in $(( $(date +%s) - start )) s"

work=build/fuzz/fuzz-work
rm -rf "$work"
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
failed=()
for t in $targets; do
  bin=build/fuzz/tests/fuzz/fuzz_$t
  seeds=tests/fuzz/corpus/$t
  [ -x "$bin" ] && [ -d "$seeds" ] || { echo "fuzz.sh: no target or seed corpus for '$t'" >&2; exit 2; }
  mkdir -p "$work/$t/corpus"
  max_len=16384
  [ "$t" = grey_decoder ] && max_len=65536
  dict=()
  [ -f tests/fuzz/dict/$t.dict ] && dict=(-dict=tests/fuzz/dict/$t.dict)
  echo "== fuzz_$t for ${seconds} s"
  # New inputs go to the work corpus; the seed corpus in the repository is read only.
  if "$bin" "$work/$t/corpus" "$seeds" "${dict[@]}" -max_total_time="$seconds" -timeout=10 \
       -rss_limit_mb=2048 -malloc_limit_mb="$malloc_mb" -max_len="$max_len" -print_final_stats=1 \
       -artifact_prefix="$work/$t/" >"$work/$t/log" 2>&1; then
    grep -E '^stat::number_of_executed_units|^#[0-9]+[[:space:]]+DONE' "$work/$t/log" | sed 's/^/   /'
  else
    echo "!! fuzz_$t: FINDING (exit $?); log $work/$t/log" >&2
    grep -E 'FINDING|ERROR:|SUMMARY:|what\(\)|runtime error|Test unit written' "$work/$t/log" | head -20 >&2 || true
    failed+=("$t")
  fi
done

if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzz.sh: findings in: ${failed[*]}" >&2
  exit 1
fi
echo "== fuzz: no findings ($(( $(date +%s) - start )) s in all)"
