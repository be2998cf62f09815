#!/bin/sh
# A GStreamer plug-in scanner that dies must not kill handcap (exit 141,
# SIGPIPE): the file is refused like any other, exit 3 with one line.
#
#   check_scanner_death.sh HANDCAP SHIM
#
# The scanner is a script that closes its stdin and lingers; GStreamer starts
# it because the registry (a fresh file) has to be built, then writes to it.
# The shim beside this script delays that write, so the scanner has always
# closed its end first: without platform/thread/signal_mask.hpp around the
# video plug-in's open, every run dies with SIGPIPE.
set -eu
handcap=$1 shim=$2
tmp=$(mktemp -d "${TMPDIR:-/tmp}/handcap-scanner-XXXXXX")
trap 'rm -rf "$tmp"' EXIT

printf 'not a video, but a file GStreamer is asked about\n' >"$tmp/clip.mp4"
printf '#!/bin/sh\nexec 0<&-\nsleep 2\n' >"$tmp/scanner"
chmod +x "$tmp/scanner"

# On a loaded machine GStreamer can find the scanner gone before its first
# write and give up without writing (seen once in a parallel ctest run: exit
# 3, no pipe write at all). handcap must survive that too, but it is not the
# situation under test, so the run is repeated (fresh registry each time)
# until a write did fail with EPIPE.
attempt=1
while :; do
  rm -f "$tmp/registry.bin" "$tmp/writes.txt"
  set +e
  env -u GST_REGISTRY_FORK GST_REGISTRY="$tmp/registry.bin" GST_PLUGIN_SCANNER="$tmp/scanner" \
    HANDCAP_SLOW_PIPE_WRITE_MS=50 HANDCAP_SLOW_PIPE_WRITE_OUT="$tmp/writes.txt" LD_PRELOAD="$shim" \
    "$handcap" track --source "file:$tmp/clip.mp4" >/dev/null 2>"$tmp/err.txt"
  rc=$?
  set -e
  echo "attempt $attempt: exit status $rc; pipe writes: $(cat "$tmp/writes.txt" 2>/dev/null | tr "\n" " ")"
  if [ "$rc" -ne 3 ]; then
    echo "FAIL: expected exit status 3 (input refused), got $rc; stderr:"
    cat "$tmp/err.txt"
    exit 1
  fi
  grep -q 'cannot open (no FFMPEG/GStreamer demuxer accepted it)' "$tmp/err.txt" || {
    echo "FAIL: the refusal is not reported; stderr:"
    cat "$tmp/err.txt"
    exit 1
  }
  # The test is only worth something when GStreamer did write to the dead scanner.
  grep -qs '^epipe [1-9]' "$tmp/writes.txt" && break
  if [ "$attempt" -ge 5 ]; then
    echo "FAIL: in 5 runs no write to the scanner failed with EPIPE: the situation under test did not happen"
    cat "$tmp/writes.txt" 2>/dev/null
    exit 1
  fi
  attempt=$((attempt + 1))
done
echo "ok"
