#!/usr/bin/env bash
# The load benchmark (issue 7). Builds Release, then for each user count starts a fresh
# embody-server and drives it with embody-sim (rooms of 25, 72 Hz, 20 s measured), and in the
# same run drives the machine's floor (echo_floor: a bare Beast echo with the same frame sizes)
# the same way. Writes build/load/report.json and build/load/report.png.
#
#   tests/load/run.sh                     # the full run: 100 250 500 1000 2000 users
#   LOAD_USERS="100 1000" LOAD_DURATION=10 tests/load/run.sh
#   LOAD_SKIP_BUILD=1 tests/load/run.sh   # reuse build/ as it is
#
# Other knobs: LOAD_RATE (72), LOAD_ROOM_SIZE (25), LOAD_SERVER_THREADS (2), LOAD_SIM_THREADS (1),
# LOAD_MOTION (synthetic), LOAD_BUILD_DIR (build), LOAD_OUT_DIR (build/load), LOAD_PRESET (release),
# LOAD_NICE (-10 as root: the session's autogroup nice, so that the server, the floor and the
# simulator get a larger share of a machine
# that other work keeps busy; the report records the load average seen at each point).
set -euo pipefail
# A session of its own: Linux groups CPU time by session (autogroup), so nice alone does nothing
# against other sessions' builds. The benchmark's session gets autogroup nice LOAD_NICE.
if [ -z "${LOAD_SESSION:-}" ] && command -v setsid >/dev/null; then
  LOAD_SESSION=1 exec setsid --wait "$0" "$@"
fi

ROOT=$(cd "$(dirname "$0")/../.." && pwd)
BUILD=${LOAD_BUILD_DIR:-$ROOT/build}
OUT=${LOAD_OUT_DIR:-$ROOT/build/load}
USERS=${LOAD_USERS:-"100 250 500 1000 2000"}
RATE=${LOAD_RATE:-72}
DURATION=${LOAD_DURATION:-20}
ROOM_SIZE=${LOAD_ROOM_SIZE:-25}
SERVER_THREADS=${LOAD_SERVER_THREADS:-2}
SIM_THREADS=${LOAD_SIM_THREADS:-1}
MOTION=${LOAD_MOTION:-synthetic}
REPLY_BYTES=$((8 + ROOM_SIZE * 128))   # a room's snapshot: 8-byte header + 25 entries of 21 bones
if [ "$(id -u)" = 0 ]; then NICE=${LOAD_NICE:--10}; else NICE=${LOAD_NICE:-0}; fi
[ -w /proc/self/autogroup ] && echo "$NICE" >/proc/self/autogroup 2>/dev/null || true

log() { echo "[load] $*" >&2; }

# 1. Build (Release: -O2 -g, so that profiles stay readable).
cd "$ROOT"
if [ -z "${LOAD_SKIP_BUILD:-}" ]; then
  if [ "$BUILD" = "$ROOT/build" ]; then
    cmake --preset "${LOAD_PRESET:-release}" >/dev/null
  else
    cmake -S "$ROOT" -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
  fi
  cmake --build "$BUILD" --target embody-server embody-sim echo_floor
fi
SERVER=$BUILD/bin/embody-server
SIM=$BUILD/bin/embody-sim
ECHO=$BUILD/bin/echo_floor
for b in "$SERVER" "$SIM" "$ECHO"; do [ -x "$b" ] || { log "missing $b"; exit 1; }; done

# 2. Tools and limits: gnuplot for the plot; a file descriptor per connection on both sides.
if ! command -v gnuplot >/dev/null; then
  log "installing gnuplot-nox"
  (apt-get install -y --no-install-recommends gnuplot-nox >/dev/null 2>&1 ||
   { apt-get update >/dev/null && apt-get install -y --no-install-recommends gnuplot-nox >/dev/null; }) ||
    log "gnuplot-nox could not be installed: no plot"
fi
ulimit -n "$(ulimit -Hn)" 2>/dev/null || true
max_users=0
for n in $USERS; do [ "$n" -gt "$max_users" ] && max_users=$n; done
if [ "$(ulimit -n)" -lt $((max_users + 200)) ]; then
  log "ulimit -n is $(ulimit -n): too few descriptors for $max_users users"; exit 1
fi
mkdir -p "$OUT"
rm -f "$OUT"/sim-*.json "$OUT"/floor-*.json "$OUT"/*.log

# Starts "$@" in the background with its port in $OUT/port; sets PID and PORT.
start_target() {
  local name=$1; shift
  rm -f "$OUT/port"
  nice -n "$NICE" "$@" --port 0 --port-file "$OUT/port" >"$OUT/$name.log" 2>&1 &
  PID=$!
  for _ in $(seq 1 200); do
    [ -s "$OUT/port" ] && break
    kill -0 "$PID" 2>/dev/null || { log "$name exited at start:"; cat "$OUT/$name.log" >&2; exit 1; }
    sleep 0.05
  done
  PORT=$(cat "$OUT/port")
}

stop_target() {
  kill -TERM "$PID" 2>/dev/null || true
  for _ in $(seq 1 100); do kill -0 "$PID" 2>/dev/null || break; sleep 0.05; done
  kill -KILL "$PID" 2>/dev/null || true
  wait "$PID" 2>/dev/null || true
}

# 3. The runs: for each user count, the server, then the floor, driven identically.
for n in $USERS; do
  rooms=$(( (n + ROOM_SIZE - 1) / ROOM_SIZE ))
  ramp=$(awk -v n="$n" 'BEGIN { r = n / 250; if (r < 1) r = 1; print r }')
  sim_args=(--users "$n" --rooms "$rooms" --rate "$RATE" --duration "$DURATION" --ramp "$ramp" --settle 2
            --threads "$SIM_THREADS" --quiet)

  log "$n users in $rooms rooms: embody-server"
  # Every simulated user comes from 127.0.0.1: the per-address caps (a defence against one
  # attacker's many sockets and rooms) must not count them as one (servers before them lack the flags).
  per_ip=()
  "$SERVER" --help | grep -q max-handshakes-per-ip && per_ip=(--max-handshakes-per-ip $((n + 100)))
  "$SERVER" --help | grep -q max-connections-per-ip &&
    per_ip+=(--max-connections-per-ip $((n + 100)) --max-rooms-per-minute $((rooms + 100)))
  start_target "server-$n" "$SERVER" --assets "$ROOT/assets" --host 127.0.0.1 --threads "$SERVER_THREADS" \
    --tick-rate "$RATE" --max-connections $((n + 100)) --max-users-per-room "$ROOM_SIZE" --log-level warn "${per_ip[@]}"
  nice -n "$NICE" "$SIM" --url "ws://127.0.0.1:$PORT/ws" "${sim_args[@]}" --motion $MOTION --json "$OUT/sim-$n.json" \
    >/dev/null 2>"$OUT/sim-$n.log" || log "embody-sim exited $? at $n users (see $OUT/sim-$n.json)"
  stop_target

  log "$n users: echo floor"
  start_target "floor-$n" "$ECHO" --host 127.0.0.1 --threads "$SERVER_THREADS" --reply-bytes "$REPLY_BYTES"
  nice -n "$NICE" "$SIM" --url "ws://127.0.0.1:$PORT/ws" "${sim_args[@]}" --echo --json "$OUT/floor-$n.json" \
    >/dev/null 2>"$OUT/floor-$n.log" || log "embody-sim --echo exited $? at $n users"
  stop_target
done

# 4. The report: one entry per user count, the server's numbers beside the floor's.
python3 - "$OUT" "$RATE" "$DURATION" "$ROOM_SIZE" "$NICE" $USERS <<'PY'
import json, os, sys, platform
out, rate, duration, room_size, nice = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
users = [int(u) for u in sys.argv[6:]]
def load(p):
    try:
        with open(p) as f: return json.load(f)
    except Exception as e:
        return None
runs = []
for n in users:
    s, f = load(f"{out}/sim-{n}.json"), load(f"{out}/floor-{n}.json")
    row = {"users": n, "rooms": (n + room_size - 1) // room_size}
    if s:
        srv = s.get("server", {})
        row.update({
            "connected": s["connected"], "latency_ms": s["latency_ms"],
            "missed_ratio": s["missed_ratio"], "snapshots_per_user_per_s": s["snapshots_per_user_per_s"],
            "errors": s["errors"], "disconnects": s["disconnects"], "late_sends": s["late_sends"],
            "bytes_in": s["bytes_in"], "bytes_out": s["bytes_out"],
            "tick_overruns": srv.get("tick_overruns"), "server_cpu_cores": srv.get("cpu_cores"),
            "server_cpu_per_user_tick_us": srv.get("cpu_per_user_tick_us"),
            "server_cpu_per_snapshot_us": srv.get("cpu_per_snapshot_us"),
            "ik_seconds": srv.get("ik_seconds"), "ticks": srv.get("ticks"),
            "memory_per_connection_bytes": srv.get("memory_per_connection_bytes"),
            "tick_mean_ms": srv.get("tick_mean_ms"), "snapshots_replaced": srv.get("snapshots_replaced"),
            "sim_cpu_per_user_tick_us": s["sim"]["cpu_per_user_tick_us"], "load_average_1m": s["load_average_1m"],
            "problems": s.get("problems", [])[:5],
        })
    if f:
        fs = f.get("server", {})
        row["floor"] = {"latency_ms": f["latency_ms"], "replies_per_user_per_s": f["snapshots_per_user_per_s"],
                        "missed_ratio": f["missed_ratio"], "cpu_cores": fs.get("cpu_cores"),
                        "cpu_per_user_tick_us": fs.get("cpu_per_user_tick_us"),
                        "cpu_per_reply_us": fs.get("cpu_per_snapshot_us"),
                        "memory_per_connection_bytes": fs.get("memory_per_connection_bytes"),
                        "errors": f["errors"], "disconnects": f["disconnects"]}
        # The ratio per frame actually written (snapshot vs reply): at overload both sides do
        # less than the nominal users x rate, and differently much.
        if s and fs.get("cpu_per_snapshot_us") and row.get("server_cpu_per_snapshot_us"):
            row["cpu_vs_floor"] = row["server_cpu_per_snapshot_us"] / fs["cpu_per_snapshot_us"]
        if s and fs.get("cpu_per_user_tick_us") and row.get("server_cpu_per_user_tick_us"):
            row["cpu_vs_floor_nominal"] = row["server_cpu_per_user_tick_us"] / fs["cpu_per_user_tick_us"]
    t = {}
    if s:
        t["p99_le_19ms"] = s["latency_ms"]["p99"] <= 19.0
        t["missed_lt_0.1pct"] = s["missed_ratio"] < 0.001
        t["no_overrun"] = row.get("tick_overruns") == 0
        t["memory_lt_64KB"] = (row.get("memory_per_connection_bytes") or 0) < 64 * 1024
        if "cpu_vs_floor" in row: t["cpu_le_1.5x_floor"] = row["cpu_vs_floor"] <= 1.5
    row["targets"] = t
    runs.append(row)
report = {"machine": {"cores": os.cpu_count(), "kernel": platform.release(),
                      "load_average_at_end": os.getloadavg(), "nice": nice},
          "rate_hz": rate, "duration_s": duration, "room_size": room_size,
          "targets": {"users": 1000, "p99_ms": 19, "missed_ratio": 0.001, "tick_overruns": 0,
                      "cpu_vs_floor": 1.5, "memory_per_connection_bytes": 65536},
          "runs": runs}
with open(f"{out}/report.json", "w") as fh: json.dump(report, fh, indent=2)
with open(f"{out}/report.dat", "w") as fh:
    fh.write("# users p50 p90 p99 p999 max server_cpu_us floor_cpu_us floor_p50 floor_p99 missed_pct"
             " server_cpu_per_snapshot_us floor_cpu_per_reply_us\n")
    for r in runs:
        if "latency_ms" not in r: continue
        l, fl = r["latency_ms"], r.get("floor", {})
        fc = fl.get("cpu_per_user_tick_us")
        fp = fl.get("latency_ms", {})
        fh.write(f'{r["users"]} {l["p50"]} {l["p90"]} {l["p99"]} {l["p999"]} {l["max"]} '
                 f'{r["server_cpu_per_user_tick_us"] if r["server_cpu_per_user_tick_us"] is not None else "NaN"} '
                 f'{fc if fc is not None else "NaN"} {fp.get("p50", "NaN")} {fp.get("p99", "NaN")} '
                 f'{100 * r["missed_ratio"]} {r.get("server_cpu_per_snapshot_us") or "NaN"} '
                 f'{fl.get("cpu_per_reply_us") or "NaN"}\n')
print(f"{'users':>6} {'p50':>7} {'p90':>7} {'p99':>7} {'p99.9':>7} {'max':>7} {'missed%':>8} {'snap/s':>7} "
      f"{'cpu us':>7} {'floor':>7} {'x':>5} {'us/snap':>7} {'us/rep':>7} {'x':>5} {'mem KB':>7} {'overrun':>7}")
for r in runs:
    if "latency_ms" not in r: print(f"{r['users']:>6} (no report)"); continue
    l = r["latency_ms"]; fc = r.get("floor", {}).get("cpu_per_user_tick_us") or float("nan")
    print(f"{r['users']:>6} {l['p50']:7.2f} {l['p90']:7.2f} {l['p99']:7.2f} {l['p999']:7.2f} {l['max']:7.1f} "
          f"{100*r['missed_ratio']:8.3f} {r['snapshots_per_user_per_s']:7.2f} "
          f"{r['server_cpu_per_user_tick_us'] or float('nan'):7.2f} {fc:7.2f} {r.get('cpu_vs_floor_nominal', float('nan')):5.2f} "
          f"{r.get('server_cpu_per_snapshot_us') or float('nan'):7.2f} {r.get('floor', {}).get('cpu_per_reply_us') or float('nan'):7.2f} "
          f"{r.get('cpu_vs_floor', float('nan')):5.2f} "
          f"{(r['memory_per_connection_bytes'] or 0)/1024:7.1f} {r['tick_overruns'] if r['tick_overruns'] is not None else '-':>7}")
PY

# 5. The plot: latency percentiles and server CPU per user-tick against users, the floor drawn in.
if command -v gnuplot >/dev/null; then
  gnuplot <<GP
set terminal png size 1400,560 font ",11"
set output "$OUT/report.png"
set multiplot layout 1,2 title "Embody load benchmark: rooms of $ROOM_SIZE, $RATE Hz, $DURATION s per point (server and simulator on this $(nproc)-core machine)"
set logscale x
set xlabel "users"
set grid
set key bottom right
set xtics (100, 250, 500, 1000, 2000)
set xrange [70:2800]
set ylabel "pose -> covering snapshot latency (ms)"
set logscale y
set title "End-to-end latency"
plot "$OUT/report.dat" using 1:2 with linespoints lw 2 title "p50", \
     "" using 1:3 with linespoints lw 2 title "p90", \
     "" using 1:4 with linespoints lw 2 title "p99", \
     "" using 1:5 with linespoints lw 2 title "p99.9", \
     "" using 1:10 with linespoints dt 2 lw 2 lc rgb "gray40" title "echo floor p99", \
     19 with lines dt 3 lw 2 lc rgb "red" title "target p99 19 ms"
unset logscale y
set title "Server CPU per user-tick (one pose in, one snapshot out)"
set ylabel "CPU microseconds"
set yrange [0:*]
set key top right
plot "$OUT/report.dat" using 1:7 with linespoints lw 2 lc rgb "blue" title "embody-server, per nominal user-tick", \
     "" using 1:12 with linespoints lw 2 lc rgb "dark-green" title "embody-server, per snapshot written", \
     "" using 1:8 with linespoints dt 2 lw 2 lc rgb "gray40" title "echo floor, per nominal user-tick", \
     "" using 1:13 with linespoints dt 2 lw 2 lc rgb "dark-olivegreen" title "echo floor, per reply written", \
     "" using 1:(1.5*\$13) with lines dt 3 lw 2 lc rgb "red" title "target: 1.5 x floor (per frame written)"
unset multiplot
GP
  log "wrote $OUT/report.json and $OUT/report.png"
else
  log "wrote $OUT/report.json (no gnuplot: no plot)"
fi
