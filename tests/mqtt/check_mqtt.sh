#!/bin/sh
# `handcap track --mqtt` against a real broker (Debian's mosquitto) on
# loopback, with a subscriber (mosquitto_sub) that receives what it publishes:
#   1. QoS 0, the broker up throughout: every frame arrives once, in order;
#   2. QoS 0, a paced replay (--replay-fps) whose broker is killed mid-run and
#      started again on the same port: the run ends with exit 0, its count of
#      sent and not-sent messages adds up to the frames, some were not sent,
#      and frames published after the restart arrive;
#   3. QoS 1, the same outage: nothing is dropped offline or lost (queued and
#      sent after reconnecting, up to the queue bound), and the subscriber
#      receives exactly the messages counted sent.
# The broker keeps its sessions across the restart (persistence), so the
# subscriber's subscription outlives the outage as a fleet's collector would.
#   check_mqtt.sh HANDCAP MOSQUITTO MOSQUITTO_SUB MOSQUITTO_PUB
set -eu
hc=$1
broker=$2
sub=$3
pub=$4
work=$(mktemp -d "${TMPDIR:-/tmp}/handcap-mqtt.XXXXXX")
pids=""
cleanup() {
  for p in $pids; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT INT TERM
fail() {
  echo "check_mqtt: $*" >&2
  for f in "$work"/*.log; do [ -f "$f" ] && { echo "--- $f" >&2; tail -n 20 "$f" >&2; }; done
  exit 1
}

port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
mkdir -p "$work/db"
cat >"$work/broker.conf" <<EOF
listener $port 127.0.0.1
allow_anonymous true
persistence true
persistence_location $work/db/
user $(id -un)
EOF

broker_pid=""
start_broker() {
  "$broker" -c "$work/broker.conf" >>"$work/broker.log" 2>&1 &
  broker_pid=$!
  pids="$pids $broker_pid"
  python3 - "$port" <<'EOF' || fail "the broker does not listen on port $port"
import socket, sys, time
for _ in range(100):
    try:
        socket.create_connection(("127.0.0.1", int(sys.argv[1])), 0.2).close()
        sys.exit(0)
    except OSError:
        time.sleep(0.05)
sys.exit(1)
EOF
}

# frames FILE: "COUNT UNIQUE LAST ORDERED" of the JSON messages (probes skipped).
frames() {
  python3 - "$1" <<'EOF'
import json, sys
seen = []
for line in open(sys.argv[1], encoding="utf-8", errors="replace"):
    line = line.strip()
    if not line.startswith("{"):
        continue
    seen.append(json.loads(line)["frame"])
print(len(seen), len(set(seen)), seen[-1] if seen else -1, int(seen == sorted(seen)))
EOF
}

# A subscriber on TOPIC, proven subscribed by a probe it receives.
start_subscriber() {
  topic=$1
  out=$2
  "$sub" -h 127.0.0.1 -p "$port" -t "$topic" -q 1 -c -i "sub-$topic" >"$out" 2>>"$work/sub.log" &
  pids="$pids $!"
  i=0
  while ! grep -q '^probe$' "$out" 2>/dev/null; do
    i=$((i + 1))
    [ $i -le 100 ] || fail "the subscriber on $topic receives nothing"
    "$pub" -h 127.0.0.1 -p "$port" -t "$topic" -m probe -q 1 2>>"$work/sub.log" || true
    sleep 0.1
  done
}

# wait_frames FILE LAST: until the message of frame LAST arrived (30 s at most).
wait_frames() {
  i=0
  while [ "$(frames "$1" | cut -d' ' -f3)" != "$2" ]; do
    i=$((i + 1))
    [ $i -le 300 ] || fail "$1: frame $2 never arrived ($(frames "$1"))"
    sleep 0.1
  done
}

# counts LOG: "PUBLISHED SENT OFFLINE FULL LOST FAILED CONNECTIONS" from the run's report.
counts() {
  sed -n 's/.*mqtt [^ ]*: \([0-9]*\) of \([0-9]*\) messages sent; not sent: \([0-9]*\) offline, \([0-9]*\) queue full, \([0-9]*\) lost, \([0-9]*\) failed; \([0-9]*\) connections.*/\2 \1 \3 \4 \5 \6 \7/p' "$1"
}

"$hc" -q synth "$work/seq" --frames 200 --size 320x240 --seed 5 || fail "handcap synth failed"
start_broker

# 1. Broker up throughout.
start_subscriber hc/all "$work/all.txt"
"$hc" track "$work/seq" --out "$work/all.csv" --mqtt "127.0.0.1:$port/hc/all" 2>"$work/all.log" ||
  fail "track --mqtt failed (exit $?)"
wait_frames "$work/all.txt" 199
set -- $(frames "$work/all.txt")
[ "$1 $2 $4" = "200 200 1" ] || fail "case 1: expected frames 0-199 once each in order, got count=$1 unique=$2 ordered=$4"
set -- $(counts "$work/all.log")
[ "$#" = 7 ] || fail "case 1: no MQTT report in the log"
[ "$1 $2" = "200 200" ] || fail "case 1: $2 of $1 messages sent, expected 200 of 200"

# 2 and 3. The broker killed once 20 frames arrived, back 1 s later.
outage() {
  qos=$1
  topic=hc/q$qos
  start_subscriber "$topic" "$work/q$qos.txt"
  "$hc" track "$work/seq" --out "$work/q$qos.csv" --replay-fps 25 --mqtt-qos "$qos" \
    --mqtt "127.0.0.1:$port/$topic" 2>"$work/q$qos.log" &
  track_pid=$!
  i=0
  while [ "$(frames "$work/q$qos.txt" | cut -d' ' -f1)" -lt 20 ]; do
    i=$((i + 1))
    [ $i -le 300 ] || fail "QoS $qos: 20 frames never arrived"
    sleep 0.05
  done
  kill "$broker_pid"
  wait "$broker_pid" 2>/dev/null || true
  sleep 1
  start_broker
  rc=0
  wait "$track_pid" || rc=$?
  [ "$rc" = 0 ] || fail "QoS $qos: track exited $rc across the broker's restart"
  wait_frames "$work/q$qos.txt" 199
}

outage 0
set -- $(counts "$work/q0.log")
[ "$#" = 7 ] || fail "QoS 0: no MQTT report in the log"
published=$1 sent=$2 not_sent=$(($3 + $4 + $5 + $6)) connections=$7
[ "$published" = 200 ] || fail "QoS 0: $published messages published, expected 200"
[ $((sent + not_sent)) = 200 ] || fail "QoS 0: $sent sent + $not_sent not sent is not 200"
[ "$not_sent" -ge 1 ] || fail "QoS 0: the outage cost no message (sent $sent)"
[ "$connections" -ge 2 ] || fail "QoS 0: $connections connections, expected a reconnection"
set -- $(frames "$work/q0.txt")
[ "$1" -le "$sent" ] && [ "$2" = "$1" ] && [ "$4" = 1 ] ||
  fail "QoS 0: received count=$1 unique=$2 ordered=$4, more than the $sent sent or out of order"
sent_q0=$sent

outage 1
set -- $(counts "$work/q1.log")
[ "$#" = 7 ] || fail "QoS 1: no MQTT report in the log"
[ "$1" = 200 ] || fail "QoS 1: $1 messages published, expected 200"
[ "$3 $5 $6" = "0 0 0" ] || fail "QoS 1: offline=$3 lost=$5 failed=$6, expected none (queued while away)"
[ $(($2 + $4)) = 200 ] || fail "QoS 1: $2 sent + $4 queue full is not 200"
sent=$2
set -- $(frames "$work/q1.txt")
[ "$2" = "$sent" ] || fail "QoS 1: the subscriber received $2 distinct frames, $sent were acknowledged"
echo "check_mqtt: ok (QoS 0 outage: $sent_q0 sent; QoS 1 outage: $sent sent)" >&2
