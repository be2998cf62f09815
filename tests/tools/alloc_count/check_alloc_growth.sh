#!/bin/sh
# Heap allocations of `handcap bench` counted from outside the process (the
# LD_PRELOAD shim beside this script), for two replay lengths with the same
# pre-render: the difference is what the hot path allocates per frame, which
# must stay below MAX_EXTRA in total (a constant, not a rate: 0 per frame is
# the design, docs/pipeline.md).
#
#   check_alloc_growth.sh HANDCAP SHIM FRAMES_SHORT FRAMES_LONG MAX_EXTRA [BENCH_ARG ...]
#
# BENCH_ARGs are passed on to both runs (e.g. --pin on).
#
# Both frame counts must be multiples of --rendered (60): bench then replays
# exactly that many (it plays whole back-and-forth passes and otherwise stops
# a few in-flight frames late, e.g. 100007 for --frames 100000).
set -eu
handcap=$1 shim=$2 short=$3 long=$4 max_extra=$5
shift 5
tmp=$(mktemp -d "${TMPDIR:-/tmp}/handcap-alloc-XXXXXX")
trap 'rm -rf "$tmp"' EXIT

count() {  # frames [bench args] -> allocations from main on
  n=$1
  shift
  HANDCAP_ALLOC_COUNT_OUT="$tmp/$n.txt" HANDCAP_ALLOC_COUNT_SITES="$tmp/$n.sites" LD_PRELOAD="$shim" \
    "$handcap" -q bench --frames "$n" --fps 0 --rendered 60 --json "$@" >"$tmp/$n.json"
  grep -q "\"frames\": $n," "$tmp/$n.json" || { echo "bench did not replay $n frames:"; cat "$tmp/$n.json"; exit 1; }
  grep -q "^main_seen 1$" "$tmp/$n.txt" || { echo "FAIL: the shim did not see main start"; cat "$tmp/$n.txt"; exit 1; }
  awk '$1 == "total" { print $2 }' "$tmp/$n.txt"
}

# The call stacks (6 frames above operator new) whose counts grew, most first,
# the first frames symbolised when addr2line is there.
show_grown_sites() {
  awk 'FNR == 1 { run++ } { n = $1; $1 = ""; c[run, $0] += n; k[$0] = 1 }
       END { for (s in k) if (c[2, s] > c[1, s]) print c[2, s] - c[1, s], s }' "$1" "$2" |
    sort -rn | head -n 8 | while read -r grown frames; do
      echo "  +$grown at:"
      for f in $frames; do
        obj=${f%+*} off=${f##*+}
        sym=""
        if command -v addr2line >/dev/null 2>&1 && [ "$obj" != "$f" ]; then
          sym=$(addr2line -f -C -e "$obj" "$off" 2>/dev/null | head -n 1 | cut -c 1-160)
        fi
        echo "    $f ${sym}"
      done
    done
}

a=$(count "$short" "$@")
b=$(count "$long" "$@")
echo "allocations: $a for $short frames, $b for $long frames (counts: $tmp/*.txt)"
cat "$tmp/$long.txt"
# The allocations made while the libraries load are left out (the shim counts
# from main on): their number depends on the machine's load, not on frames.
# The shim must have seen the process at all (start-up alone allocates thousands).
[ "$a" -gt 1000 ] || { echo "FAIL: the shim counted only $a allocations"; exit 1; }
extra=$((b - a))
per_frame_milli=$((extra * 1000 / (long - short)))
echo "extra for $((long - short)) more frames: $extra ($per_frame_milli per 1000 frames)"
if [ "$extra" -gt "$max_extra" ]; then
  echo "FAIL: allocations grow with the number of frames (limit $max_extra); the call sites that grew:"
  show_grown_sites "$tmp/$short.sites" "$tmp/$long.sites"
  exit 1
fi
