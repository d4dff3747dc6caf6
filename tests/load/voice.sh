#!/usr/bin/env bash
# The voice benchmark (issue 18): for each user count, the same load run (rooms of 25, 72 Hz) with
# every user listening and a quarter of them talking (embody-sim --talkers 0.25: a 60-byte voice
# frame every 20 ms), against the same run in silence. Runs alternate (silent, talking, silent,
# talking, ...) so that drift of the machine falls on both. Writes build/load/voice.json and prints
# the snapshot latency p99 and the server's CPU per user-tick of each, and the ratios.
#
#   tests/load/voice.sh                          # 250 and 500 users, 2 pairs of 20 s each
#   VOICE_USERS="250" VOICE_PAIRS=3 VOICE_DURATION=30 tests/load/voice.sh
#
# Reuses build/ as it is (build embody-server and embody-sim first). Knobs: VOICE_TALKERS (0.25),
# LOAD_SERVER_THREADS (2), LOAD_NICE (-10 as root), as tests/load/run.sh.
set -euo pipefail
if [ -z "${LOAD_SESSION:-}" ] && command -v setsid >/dev/null; then
  LOAD_SESSION=1 exec setsid --wait "$0" "$@"
fi
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
BUILD=${LOAD_BUILD_DIR:-$ROOT/build}
OUT=${LOAD_OUT_DIR:-$BUILD/load}
USERS=${VOICE_USERS:-"250 500"}
PAIRS=${VOICE_PAIRS:-2}
DURATION=${VOICE_DURATION:-20}
TALKERS=${VOICE_TALKERS:-0.25}
ROOM_SIZE=25
SERVER_THREADS=${LOAD_SERVER_THREADS:-2}
if [ "$(id -u)" = 0 ]; then NICE=${LOAD_NICE:--10}; else NICE=${LOAD_NICE:-0}; fi
[ -w /proc/self/autogroup ] && echo "$NICE" >/proc/self/autogroup 2>/dev/null || true
SERVER=$BUILD/bin/embody-server
SIM=$BUILD/bin/embody-sim
for b in "$SERVER" "$SIM"; do [ -x "$b" ] || { echo "voice.sh: missing $b (build it first)" >&2; exit 1; }; done
ulimit -n "$(ulimit -Hn)" 2>/dev/null || true
mkdir -p "$OUT"
rm -f "$OUT"/voice-*.json

run_one() {  # users talkers tag
  local n=$1 talkers=$2 tag=$3
  local rooms=$(( (n + ROOM_SIZE - 1) / ROOM_SIZE ))
  rm -f "$OUT/voice-port"
  nice -n "$NICE" "$SERVER" --assets "$ROOT/assets" --host 127.0.0.1 --port 0 --port-file "$OUT/voice-port" \
    --threads "$SERVER_THREADS" --max-connections $((n + 100)) --max-users-per-room "$ROOM_SIZE" \
    --max-handshakes-per-ip $((n + 100)) --max-connections-per-ip $((n + 100)) --max-rooms-per-minute $((rooms + 100)) \
    --log-level warn >"$OUT/voice-server.log" 2>&1 &
  local pid=$!
  for _ in $(seq 1 200); do [ -s "$OUT/voice-port" ] && break; sleep 0.05; done
  local talk=()
  [ "$talkers" != 0 ] && talk=(--talkers "$talkers")
  nice -n "$NICE" "$SIM" --url "ws://127.0.0.1:$(cat "$OUT/voice-port")/ws" --users "$n" --rooms "$rooms" --rate 72 \
    --duration "$DURATION" --ramp 2 --settle 2 --quiet "${talk[@]}" --json "$OUT/voice-$n-$tag.json" \
    >/dev/null 2>"$OUT/voice-sim.log" || echo "voice.sh: embody-sim exited $? ($n users, $tag)" >&2
  kill -TERM "$pid" 2>/dev/null || true
  wait "$pid" 2>/dev/null || true
}

for n in $USERS; do
  for i in $(seq 1 "$PAIRS"); do
    echo "[voice] $n users, pair $i: silent" >&2
    run_one "$n" 0 "silent-$i"
    echo "[voice] $n users, pair $i: a share of $TALKERS talking" >&2
    run_one "$n" "$TALKERS" "talking-$i"
  done
done

python3 - "$OUT" "$PAIRS" $USERS <<'PY'
import json, sys, statistics
out, pairs, users = sys.argv[1], int(sys.argv[2]), [int(u) for u in sys.argv[3:]]
report = {"runs": []}
print(f"{'users':>6} {'run':>10} {'p50':>6} {'p99':>6} {'cpu us':>7} {'missed%':>8} {'voice heard':>11} {'voice p99':>9} {'dropped':>7}")
for n in users:
    rows = {"silent": [], "talking": []}
    for kind in rows:
        for i in range(1, pairs + 1):
            try:
                j = json.load(open(f"{out}/voice-{n}-{kind}-{i}.json"))
            except Exception:
                continue
            s = j.get("server", {})
            v = j.get("voice", {})
            row = {"p50": j["latency_ms"]["p50"], "p99": j["latency_ms"]["p99"],
                   "cpu_per_user_tick_us": s.get("cpu_per_user_tick_us"), "missed_ratio": j["missed_ratio"],
                   "errors": j["errors"], "voice_records_heard": v.get("records_heard", 0),
                   "voice_latency_p99_ms": v.get("latency_ms", {}).get("p99"),
                   "voice_own_heard": v.get("own_records_heard", 0), "voice_dropped": s.get("voice_dropped", 0),
                   "tick_overruns": s.get("tick_overruns")}
            rows[kind].append(row)
            print(f"{n:>6} {kind + '-' + str(i):>10} {row['p50']:6.2f} {row['p99']:6.2f} {row['cpu_per_user_tick_us'] or 0:7.2f} "
                  f"{100 * row['missed_ratio']:8.3f} {row['voice_records_heard']:>11} {row['voice_latency_p99_ms'] or 0:9.2f} "
                  f"{row['voice_dropped'] or 0:>7.0f}")
    med = lambda kind, key: statistics.median([r[key] for r in rows[kind] if r[key] is not None]) if rows[kind] else None
    summary = {"users": n, "silent": rows["silent"], "talking": rows["talking"]}
    if rows["silent"] and rows["talking"]:
        summary["p99_ratio"] = med("talking", "p99") / med("silent", "p99")
        summary["cpu_ratio"] = med("talking", "cpu_per_user_tick_us") / med("silent", "cpu_per_user_tick_us")
        print(f"{n:>6} medians: p99 {med('silent', 'p99'):.2f} -> {med('talking', 'p99'):.2f} ms (x{summary['p99_ratio']:.3f}), "
              f"CPU per user-tick {med('silent', 'cpu_per_user_tick_us'):.2f} -> {med('talking', 'cpu_per_user_tick_us'):.2f} us "
              f"(x{summary['cpu_ratio']:.3f})")
    report["runs"].append(summary)
json.dump(report, open(f"{out}/voice.json", "w"), indent=2)
PY
