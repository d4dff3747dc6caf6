#!/usr/bin/env bash
# The chaos run by hand (issue 13): a fresh embody-server (with a fresh redis-server as its cluster
# directory when one is installed) on free loopback ports, then embody-sim --chaos SECONDS against
# it with the process, /healthz, /metrics, the rooms' snapshots and the Redis claims checked.
#   tests/sim/chaos.sh SECONDS [--tsan|--asan] [embody-sim chaos options ...]
# --tsan / --asan use the binaries of build-tsan / build-asan (build them first:
#   cmake --preset tsan && cmake --build build-tsan --target embody-server embody-sim);
# default: build/. The server's log is checked for sanitizer reports too.
# Writes $EMBODY_CHAOS_OUT (default <build>/chaos): report.json, chaos.log, server.log.
# Exit status: the simulator's (0: no finding, 1: findings), or 1 for a sanitizer report.
set -euo pipefail
seconds=${1:?usage: chaos.sh SECONDS [--tsan|--asan] [chaos options ...]}
shift
src=$(cd "$(dirname "$0")/../.." && pwd)
build=$src/build
slow=()
case "${1:-}" in
  # A sanitized server answers slower: give the checkpoints longer to agree (options after this
  # one still override it).
  # Their servers keep freed memory in quarantine and do not give their high-water mark back
  # (ASan: 140 -> 550 MB over 5 minutes with no leak; the release server 9.4 -> 11.0 MB over 10):
  # leaks are LeakSanitizer's to find at exit, the resident-size check is the release run's.
  --tsan) build=$src/build-tsan; slow=(--settle-timeout 15 --memory-slack-mb 320); shift ;;
  --asan) build=$src/build-asan; slow=(--settle-timeout 10 --memory-slack-mb 1024); shift ;;
esac
out=${EMBODY_CHAOS_OUT:-$build/chaos}
mkdir -p "$out"
for b in embody-server embody-sim; do
  [ -x "$build/bin/$b" ] || { echo "chaos.sh: $build/bin/$b is missing (build it first)" >&2; exit 2; }
done
free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }

pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; wait 2>/dev/null || true; }
trap cleanup EXIT

lease=3000
redis_args=()
server_args=()
if command -v redis-server >/dev/null; then
  rport=$(free_port)
  redis-server --port "$rport" --bind 127.0.0.1 --save "" --appendonly no --loglevel warning >/dev/null &
  pids+=($!)
  for _ in $(seq 100); do redis-cli -p "$rport" ping >/dev/null 2>&1 && break; sleep 0.05; done
  redis_args=(--redis "127.0.0.1:$rport" --lease-ms "$lease")
  server_args=(--redis "127.0.0.1:$rport" --node-id chaos-a --lease-ms "$lease")
fi

rm -f "$out/port"
"$build/bin/embody-server" --host 127.0.0.1 --port 0 --port-file "$out/port" --assets "$src/assets" \
  --log-level info "${server_args[@]}" >"$out/server.log" 2>&1 &
server=$!
pids+=($server)
for _ in $(seq 400); do [ -s "$out/port" ] && break; sleep 0.05; done
[ -s "$out/port" ] || { echo "chaos.sh: the server did not start; see $out/server.log" >&2; exit 2; }
port=$(cat "$out/port")

set +e
"$build/bin/embody-sim" --chaos "$seconds" --url "ws://127.0.0.1:$port/ws" --server-pid "$server" \
  "${redis_args[@]}" "${slow[@]}" --json "$out/report.json" "$@" >"$out/chaos.log" 2>&1
rc=$?
set -e
# SIGTERM: a sanitizer build's exit checks (LeakSanitizer) run and land in the log.
kill -TERM "$server" 2>/dev/null || true
for _ in $(seq 100); do kill -0 "$server" 2>/dev/null || break; sleep 0.1; done
grep '^\[chaos\]' "$out/chaos.log" | tail -40 || true
if grep -qE 'ERROR: (Address|Leak)Sanitizer|WARNING: ThreadSanitizer|runtime error:' "$out/server.log"; then
  echo "chaos.sh: sanitizer report in $out/server.log:" >&2
  grep -m1 -A40 -E 'ERROR: (Address|Leak)Sanitizer|WARNING: ThreadSanitizer|runtime error:' "$out/server.log" >&2 || true
  rc=1
fi
echo "chaos.sh: exit $rc; report $out/report.json"
exit $rc
