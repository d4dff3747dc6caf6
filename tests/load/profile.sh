#!/usr/bin/env bash
# Where the server's time goes under load (issue 7): starts embody-server, drives it with
# embody-sim (default 1000 users, rooms of 25, 72 Hz) and samples the server while the
# simulator's window runs. perf with the software cpu-clock event when it works here
# (hardware counters are not exposed on this VM), else gdb stack sampling.
# Writes build/load/profile.txt (flat and caller views) and build/load/profile-sim.json.
#
#   LOAD_SKIP_BUILD=1 tests/load/profile.sh        # PROFILE_USERS, PROFILE_SECONDS
set -euo pipefail
# A session of its own: Linux groups CPU time by session (autogroup), so nice alone does nothing
# against other sessions' builds. The benchmark's session gets autogroup nice LOAD_NICE.
if [ -z "${LOAD_SESSION:-}" ] && command -v setsid >/dev/null; then
  LOAD_SESSION=1 exec setsid --wait "$0" "$@"
fi
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
BUILD=${LOAD_BUILD_DIR:-$ROOT/build}
OUT=${LOAD_OUT_DIR:-$ROOT/build/load}
USERS=${PROFILE_USERS:-1000}
SECONDS_SAMPLED=${PROFILE_SECONDS:-8}
RATE=${LOAD_RATE:-72}
mkdir -p "$OUT"
if [ "$(id -u)" = 0 ]; then NICE=${LOAD_NICE:--10}; else NICE=${LOAD_NICE:-0}; fi
[ -w /proc/self/autogroup ] && echo "$NICE" >/proc/self/autogroup 2>/dev/null || true
ulimit -n "$(ulimit -Hn)" 2>/dev/null || true
if [ -z "${LOAD_SKIP_BUILD:-}" ]; then
  cmake --preset release >/dev/null && cmake --build "$BUILD" --target embody-server embody-sim
fi
rm -f "$OUT/port"
nice -n "$NICE" "$BUILD/bin/embody-server" --assets "$ROOT/assets" --host 127.0.0.1 --port 0 --port-file "$OUT/port" \
  --threads 2 --tick-rate "$RATE" --max-connections $((USERS + 100)) --max-users-per-room 25 --log-level warn \
  --max-handshakes-per-ip $((USERS + 100)) --max-connections-per-ip $((USERS + 100)) --max-rooms-per-minute $((USERS / 25 + 100)) \
  >"$OUT/profile-server.log" 2>&1 &
PID=$!
trap 'kill -TERM $PID 2>/dev/null || true' EXIT
for _ in $(seq 1 200); do [ -s "$OUT/port" ] && break; sleep 0.05; done
PORT=$(cat "$OUT/port")
ramp=$(( USERS / 250 > 1 ? USERS / 250 : 1 ))
nice -n "$NICE" "$BUILD/bin/embody-sim" --url "ws://127.0.0.1:$PORT/ws" --users "$USERS" --rooms $(( (USERS + 24) / 25 )) \
  --rate "$RATE" --duration $((SECONDS_SAMPLED + 4)) --ramp "$ramp" --settle 2 --quiet \
  --json "$OUT/profile-sim.json" >/dev/null 2>"$OUT/profile-sim.log" &
SIM=$!
sleep $((ramp + 4))
{
  echo "# embody-server under $USERS users at $RATE Hz, sampled for $SECONDS_SAMPLED s ($(date -u +%FT%TZ), load $(cut -d' ' -f1-3 /proc/loadavg))"
  if perf record -e cpu-clock -F 499 --call-graph dwarf,8192 -o "$OUT/perf.data" -p "$PID" -- sleep "$SECONDS_SAMPLED" >/dev/null 2>"$OUT/perf-record.log"; then
    set +o pipefail  # head closes the pipe early
    report() { perf report -i "$OUT/perf.data" --stdio -g none "$@" 2>/dev/null | grep '%' | cut -c1-160; }
    perf report -i "$OUT/perf.data" --stdio -g none 2>/dev/null | grep -m2 -E '^# (Samples|Event count)'
    echo "## self time by shared object"
    report --no-children --sort dso | head -8
    echo "## self time by symbol"
    report --no-children --sort symbol | head -45
    echo "## inclusive time (self + callees) of the server's own entry points"
    report --children --sort symbol | grep -E 'Room::tick|Room::on_tick|embody::solve|solve_full|SnapshotWriter|pack_quat|offer_snapshot|maybe_write|on_write|on_read|handle_binary|decode_pose|validate_tracking|__libc_sendmsg|__libc_recvmsg|tcp_sendmsg|tcp_recvmsg|malloc|_int_free|strand_executor_service::do_execute|scheduler::do_run_one' | head -40
    set -o pipefail
  else
    echo "## perf unavailable ($(head -1 "$OUT/perf-record.log")): gdb stack samples"
    set +o pipefail
    for _ in $(seq 1 40); do
      gdb -p "$PID" -batch -ex "thread apply all bt 12" 2>/dev/null | grep '^#' ; echo ----; sleep 0.2
    done | awk '/^#/ { sub(/^#[0-9]+ +(0x[0-9a-f]+ in )?/, ""); sub(/ \(.*/, ""); c[$0]++ } END { for (k in c) print c[k], k }' | sort -rn | head -50
    set -o pipefail
  fi
} >"$OUT/profile.txt"
wait "$SIM" || true
echo "wrote $OUT/profile.txt" >&2
