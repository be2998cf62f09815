#!/bin/sh
# The installed package (issue 23): `cmake --install` into a temporary prefix,
# the example (examples/track_sequence) built against it twice, with
# find_package(handcap) and with `pkg-config --cflags --libs handcap`, and
# both run on a synthetic sequence made by the installed `handcap synth`.
# Their rows must be those of the installed `handcap track` on the same
# sequence, column for column (frame, pose, joints, status) and text for text.
# With HANDCAP_PYTHON set (an interpreter), the installed Python module must
# import from the prefix alone and give the same rows.
#   check_install.sh BUILD_DIR SOURCE_DIR [FRAMES]
set -eu
build=$1
src=$2
frames=${3:-24}
work=$(mktemp -d "${TMPDIR:-/tmp}/handcap-install.XXXXXX")
trap 'rm -rf "$work"' EXIT INT TERM
fail() { echo "check_install: $*" >&2; exit 1; }

cmake --install "$build" --prefix "$work/p" >"$work/install.log" 2>&1 || { cat "$work/install.log" >&2; fail "cmake --install failed"; }
for f in bin/handcap include/handcap/handcap.hpp include/handcap/version.hpp lib/handcap/libhandcap_video.so \
         lib/cmake/handcap/handcapConfig.cmake lib/cmake/handcap/handcapConfigVersion.cmake lib/pkgconfig/handcap.pc; do
  [ -e "$work/p/$f" ] || fail "not installed: $f"
done
ls "$work/p/lib"/libhandcap.so* >/dev/null 2>&1 || fail "not installed: lib/libhandcap.so"

# With CMake: find_package(handcap 0.1) from the prefix alone.
cmake -S "$src/examples/track_sequence" -B "$work/cmake-build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$work/p" >"$work/cmake.log" 2>&1 || { cat "$work/cmake.log" >&2; fail "example: cmake configure failed"; }
cmake --build "$work/cmake-build" >>"$work/cmake.log" 2>&1 || { cat "$work/cmake.log" >&2; fail "example: cmake build failed"; }

# With pkg-config (the library's path given to the loader with -rpath).
flags=$(PKG_CONFIG_PATH="$work/p/lib/pkgconfig" pkg-config --cflags --libs handcap) || fail "pkg-config --cflags --libs handcap failed"
${CXX:-c++} -std=c++17 -O2 "$src/examples/track_sequence/track_sequence.cpp" $flags -Wl,-rpath,"$work/p/lib" \
  -o "$work/pc-example" || fail "example: build with pkg-config flags failed"

"$work/p/bin/handcap" -q synth "$work/seq" --frames "$frames" --seed 3 || fail "handcap synth failed"
"$work/p/bin/handcap" -q track "$work/seq" --out "$work/track.csv" || fail "handcap track failed"
"$work/cmake-build/track_sequence" "$work/seq" >"$work/cmake.csv" || fail "example (CMake) failed"
"$work/pc-example" "$work/seq" >"$work/pc.csv" || fail "example (pkg-config) failed"

# The example's columns, picked from the program's CSV by name.
awk -F, 'NR == FNR { if (FNR == 1) for (i = 1; i <= NF; ++i) want[i] = $i; next }
         FNR == 1 { for (i = 1; i <= NF; ++i) at[$i] = i; for (i in want) if (!(want[i] in at)) { print "no column " want[i] > "/dev/stderr"; exit 1 } }
         { line = ""; for (i = 1; i in want; ++i) line = line (i > 1 ? "," : "") $(at[want[i]]); print line }' \
  "$work/cmake.csv" "$work/track.csv" >"$work/expected.csv" || fail "cannot read the program's CSV"
rows=$(($(wc -l <"$work/expected.csv") - 1))
[ "$rows" -eq "$frames" ] || fail "handcap track wrote $rows rows for $frames frames"
cmp -s "$work/expected.csv" "$work/cmake.csv" || { diff "$work/expected.csv" "$work/cmake.csv" | head -5 >&2; fail "example (CMake) differs from handcap track"; }
cmp -s "$work/expected.csv" "$work/pc.csv" || { diff "$work/expected.csv" "$work/pc.csv" | head -5 >&2; fail "example (pkg-config) differs from handcap track"; }
if [ -n "${HANDCAP_PYTHON:-}" ]; then
  PYTHONPATH="$work/p/lib/python3/dist-packages" "$HANDCAP_PYTHON" - "$work/seq" >"$work/py.csv" <<'EOF' || fail "installed Python module failed"
import sys
import handcap
source = handcap.Source(sys.argv[1])
tracker = handcap.Tracker(source.tracker_settings())
print(",".join(("frame",) + handcap.POSE_FIELDS + handcap.JOINT_NAMES + ("status",)))
for index, frame in source:
    r = tracker.process(frame, index)
    p = r.pose
    print(",".join([str(r.frame), "%.4f" % p[0], "%.4f" % p[1], "%.6f" % p[2]] + ["%.8f" % q for q in p[3:]] +
                   ["%.4f" % a for a in r.joints] + [r.status]))
EOF
  cmp -s "$work/expected.csv" "$work/py.csv" || { diff "$work/expected.csv" "$work/py.csv" | head -5 >&2; fail "installed Python module differs from handcap track"; }
  python_note=", Python"
fi
ok=$(grep -c ',ok$' "$work/cmake.csv" || true)
[ "$ok" -gt 0 ] || fail "no frame tracked ok"
echo "check_install: $rows rows, $ok ok, identical from CMake, pkg-config${python_note:-} and handcap track"
