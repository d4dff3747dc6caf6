#!/usr/bin/env bash
# Builds the Embody image with podman and checks it end to end:
#   lint of docker/Dockerfile; image build (multi-stage, compiles the server);
#   one node: /healthz, the container's own HEALTHCHECK, static files, a non-root user, a real
#     WebSocket session from the host (hello, ping, pose -> snapshot, bye), SIGTERM -> close 1001 and exit 0;
#   EMBODY_* configuration and an avatars folder mounted at /app/assets/avatars;
#   an upload kept in the /app/data volume: listed and served by a new container on that volume;
#   a cluster: Redis and two node containers on a podman network; a hello to node 2 for a room that
#     lives on node 1 gets {"type":"redirect","url":...}, and following it joins the first user;
#     Redis stopped: nodes degraded but healthy, back to ok when it returns;
#   docker/compose.yaml as the README gives it, with podman-compose: Redis and two nodes on 8081/8082
#     healthy, a redirect from node2 to node1 (skipped when podman-compose is missing or the ports are taken).
# Prints "SKIPPED: <reason>" and exits 0 when podman cannot run containers on this machine.
#
# Podman set-up (README.md, Deploying): runc runtime, lowered ulimits, vfs storage in
# $EMBODY_PODMAN_DIR (default /var/tmp/embody-podman; the base images and the build cache stay there
# between runs). No registry reachable: debian:bookworm is made with debootstrap and tagged
# debian:bookworm-slim too.
#   EMBODY_IMAGE   tag of the image to build (default localhost/embody-server:test)
#   EMBODY_PODMAN_DIR  podman storage and config (default /var/tmp/embody-podman)
#   EMBODY_TEST_BUILD=0   test the image already built instead of building it
#   EMBODY_TEST_NETWORK=host   use host networking even when bridge networking works
#   EMBODY_TEST_COMPOSE=0   skip the compose.yaml check
set -uo pipefail
cd "$(dirname "$0")/.."
T0=$(date +%s)
phase_start=$T0
TIMES=()
phase() { local now; now=$(date +%s); TIMES+=("$1 $((now - phase_start))s"); phase_start=$now; }
skip() { echo "SKIPPED: $*"; exit 0; }
log() { echo "docker/test.sh: $*"; }

command -v podman >/dev/null || skip "podman is not installed (apt-get install podman buildah runc debootstrap)"
command -v python3 >/dev/null || skip "python3 is needed for the WebSocket checks"
command -v curl >/dev/null || skip "curl is needed for the HTTP checks"

W=${EMBODY_PODMAN_DIR:-/var/tmp/embody-podman}
IMAGE=${EMBODY_IMAGE:-localhost/embody-server:test}
REDIS_IMAGE=localhost/embody-redis:test
mkdir -p "$W/tmp" "$W/run" "$W/storage"
: > "$W/podman.err"
cat > "$W/storage.conf" <<C
[storage]
driver = "vfs"
runroot = "$W/run"
graphroot = "$W/storage"
C
cat > "$W/containers.conf" <<C
[containers]
default_ulimits = ["nofile=4096:4096", "nproc=4096:4096"]
[engine]
runtime = "runc"
[network]
network_backend = "netavark"
C
export CONTAINERS_STORAGE_CONF=$W/storage.conf CONTAINERS_CONF=$W/containers.conf TMPDIR=$W/tmp
PODMAN=(podman --runtime runc)
LIMITS=(--ulimit nofile=4096:4096 --ulimit nproc=4096:4096)

ID=embody-test-$$
NET=$ID-net
CONTAINERS=()
TMP=$(mktemp -d)
cleanup() {
  for c in "${CONTAINERS[@]}"; do "${PODMAN[@]}" rm -f -t 2 "$c" >/dev/null 2>&1; done
  "${PODMAN[@]}" network rm -f "$NET" >/dev/null 2>&1
  "${PODMAN[@]}" volume rm -f "$ID-data" >/dev/null 2>&1
  rm -rf "$TMP"
}
trap cleanup EXIT
fail() {
  echo "FAILED: docker/test.sh: $*"
  for c in "${CONTAINERS[@]}"; do
    echo "--- podman logs $c (last 20 lines)"; "${PODMAN[@]}" logs "$c" 2>&1 | tail -20
  done
  exit 1
}
free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
# run NAME ARGS...: a detached container that cleanup removes
# (podman's complaints about systemd timers for health checks, when systemd is not running, go to $W/podman.err)
run() {
  local n=$1; shift; CONTAINERS+=("$n")
  "${PODMAN[@]}" run -d --name "$n" "${LIMITS[@]}" "$@" >/dev/null 2>"$TMP/run.err" && cat "$TMP/run.err" >> "$W/podman.err" ||
    { cat "$TMP/run.err"; return 1; }
}
# health URL WANT [SECONDS]: polls /healthz until its JSON status is WANT
health() {
  local url=$1 want=$2 end=$(($(date +%s) + ${3:-60})) body=""
  while [ "$(date +%s)" -lt "$end" ]; do
    body=$(curl -s --max-time 2 "$url/healthz")
    if [ -n "$body" ] && [ "$(python3 -c 'import json,sys; print(json.loads(sys.argv[1]).get("status"))' "$body" 2>/dev/null)" = "$want" ]; then
      echo "$body"; return 0
    fi
    sleep 0.5
  done
  echo "last /healthz answer: ${body:-none}"; return 1
}
http_code() { curl -s -o /dev/null -w '%{http_code}' --max-time 5 "$1"; }
container_health() {  # runs the image's HEALTHCHECK once in container $1
  "${PODMAN[@]}" healthcheck run "$1" >/dev/null 2>&1 && echo healthy || echo unhealthy
}

# ---- lint ----
if command -v npx >/dev/null; then
  lint=$(timeout 180 npx --yes dockerfile-utils lint docker/Dockerfile 2>&1); rc=$?
  if [ $rc -ne 0 ] || [ -n "$(grep -v '^npm \(notice\|warn\)' <<<"$lint" | grep -v '^\s*$')" ]; then
    if grep -qiE 'ENOTFOUND|ETIMEDOUT|EAI_AGAIN|network' <<<"$lint"; then log "lint skipped (npm registry unreachable)"
    else echo "$lint"; fail "dockerfile-utils lint found problems in docker/Dockerfile"; fi
  else log "dockerfile-utils lint: docker/Dockerfile clean"; fi
else log "lint skipped: npx not installed"; fi
phase lint

# ---- base images ----
if ! "${PODMAN[@]}" image exists debian:bookworm || ! "${PODMAN[@]}" image exists debian:bookworm-slim; then
  if timeout 30 "${PODMAN[@]}" pull -q docker.io/library/debian:bookworm >/dev/null 2>&1 &&
     timeout 60 "${PODMAN[@]}" pull -q docker.io/library/debian:bookworm-slim >/dev/null 2>&1; then
    log "pulled debian:bookworm and debian:bookworm-slim"
  else
    command -v debootstrap >/dev/null || skip "no registry reachable and debootstrap is not installed to make debian:bookworm"
    log "no registry reachable: making debian:bookworm with debootstrap (cached in $W)"
    rm -rf "$W/rootfs"
    debootstrap --variant=minbase bookworm "$W/rootfs" > "$W/debootstrap.log" 2>&1 ||
      skip "debootstrap failed: $(tail -1 "$W/debootstrap.log")"
    tar -C "$W/rootfs" -c . | "${PODMAN[@]}" import --change 'CMD ["/bin/bash"]' - localhost/debian:bookworm >/dev/null ||
      skip "podman import of the debootstrap tree failed"
    rm -rf "$W/rootfs"
    "${PODMAN[@]}" tag localhost/debian:bookworm localhost/debian:bookworm-slim
  fi
  phase base-image
fi
# Bridge networking (a podman network, -p) needs iptables; without it, host networking with distinct ports.
NETMODE=${EMBODY_TEST_NETWORK:-}
BUILD_NET=()
if [ "$NETMODE" != host ]; then
  probe=$("${PODMAN[@]}" run --rm "${LIMITS[@]}" debian:bookworm-slim echo container-ok 2>&1)
  [ "$probe" = container-ok ] && NETMODE=bridge
fi
if [ "$NETMODE" != bridge ]; then
  probe_host=$("${PODMAN[@]}" run --rm --network host "${LIMITS[@]}" debian:bookworm-slim echo container-ok 2>&1)
  [ "$probe_host" = container-ok ] || skip "podman cannot run containers here: $(tail -1 <<<"${probe:-$probe_host}")"
  [ -n "${probe:-}" ] && log "bridge networking unavailable ($(tail -1 <<<"$probe")): using host networking"
  NETMODE=host BUILD_NET=(--network host)
fi
log "podman $(podman --version | awk '{print $3}'), runc, vfs storage in $W, $NETMODE networking"
# publish HOSTPORT [INNERPORT]: how a server container is reached on 127.0.0.1:HOSTPORT
publish() {
  if [ $NETMODE = bridge ]; then echo "-p 127.0.0.1:$1:${2:-8080}${2:+ -e EMBODY_PORT=$2}"
  else echo "--network host -e EMBODY_HOST=127.0.0.1 -e EMBODY_PORT=$1"; fi
}

# ---- images ----
if [ "${EMBODY_TEST_BUILD:-1}" = 0 ] && "${PODMAN[@]}" image exists "$IMAGE"; then
  log "EMBODY_TEST_BUILD=0: testing the existing $IMAGE"
else
  # The web stage fetches three.js over HTTPS: trust what this host trusts (a proxy's CA, say),
  # through a bind mount that only the build's RUN steps see (nothing of it lands in the image).
  CA=()
  if [ -f /etc/ssl/certs/ca-certificates.crt ]; then
    CA=(-v /etc/ssl/certs/ca-certificates.crt:/run/host-ca-certificates.crt:ro
        --build-arg CURL_CA_BUNDLE=/run/host-ca-certificates.crt)
  fi
  blog=$W/build-$ID.log
  log "building $IMAGE (compiles the server; cached layers and the build folder are reused; log: $blog)"
  "${PODMAN[@]}" build --format docker "${LIMITS[@]}" "${BUILD_NET[@]}" "${CA[@]}" -f docker/Dockerfile -t "$IMAGE" . > "$blog" 2>&1 ||
    { tail -40 "$blog"; fail "podman build failed (full log: $blog)"; }
  "${PODMAN[@]}" image exists "$IMAGE" || fail "podman build ended without an image $IMAGE (log: $blog)"
  mv -f "$blog" "$W/build.log"
  phase image-build
fi
size=$("${PODMAN[@]}" image inspect -f '{{.Size}}' "$IMAGE")
log "image $IMAGE: $((size / 1000000)) MB"
if ! "${PODMAN[@]}" image exists "$REDIS_IMAGE"; then
  if timeout 30 "${PODMAN[@]}" pull -q docker.io/library/redis:7-bookworm >/dev/null 2>&1; then
    "${PODMAN[@]}" tag docker.io/library/redis:7-bookworm "$REDIS_IMAGE"
  else
    mkdir -p "$TMP/redis"
    cat > "$TMP/redis/Containerfile" <<'C'
FROM debian:bookworm-slim
RUN apt-get update -q && apt-get install -y -q --no-install-recommends redis-server && rm -rf /var/lib/apt/lists/*
USER redis
CMD ["redis-server", "--bind", "0.0.0.0", "--protected-mode", "no", "--save", "", "--appendonly", "no"]
C
    "${PODMAN[@]}" build "${LIMITS[@]}" "${BUILD_NET[@]}" -t "$REDIS_IMAGE" "$TMP/redis" > "$W/redis-build.log" 2>&1 ||
      { tail -20 "$W/redis-build.log"; fail "building a Redis image failed"; }
  fi
  phase redis-image
fi

# ---- one node ----
P1=$(free_port)
run $ID-single $(publish $P1) "$IMAGE" || fail "podman run of $IMAGE failed"
U1=http://127.0.0.1:$P1
h=$(health $U1 ok 60) || fail "one node: /healthz never said ok: $h"
log "one node: /healthz $h"
for path in / /api/avatars /node_modules/three/build/three.module.js /protocol/embody-protocol.js; do
  code=$(http_code "$U1$path"); [ "$code" = 200 ] || fail "one node: GET $path answered $code"
done
avatars=$(curl -s $U1/api/avatars | python3 -c 'import json,sys; j=json.load(sys.stdin); print(len(j["avatars"] if isinstance(j,dict) else j))')
[ "${avatars:-0}" -ge 1 ] || fail "one node: /api/avatars lists no avatar"
log "one node: /, /api/avatars ($avatars avatars), three.js and the protocol codec served"
[ "$(container_health $ID-single)" = healthy ] || fail "one node: the image's HEALTHCHECK failed"
uid=$("${PODMAN[@]}" exec $ID-single id -u)
[ "$uid" != 0 ] || fail "one node: the server runs as root"
log "one node: HEALTHCHECK healthy, server runs as uid $uid"
python3 docker/ws_probe.py session ws://127.0.0.1:$P1/ws lobby | sed 's/^/    /'
[ "${PIPESTATUS[0]}" = 0 ] || fail "one node: WebSocket session"
python3 docker/ws_probe.py hold ws://127.0.0.1:$P1/ws lobby "$TMP/held" > "$TMP/hold.out" 2>&1 &
hold_pid=$!
for _ in $(seq 50); do [ -f "$TMP/held" ] && break; sleep 0.1; done
[ -f "$TMP/held" ] || { cat "$TMP/hold.out"; fail "one node: second WebSocket session did not start"; }
t_stop=$(date +%s.%N)
"${PODMAN[@]}" stop -t 20 $ID-single >/dev/null 2>>"$W/podman.err"
t_stop=$(python3 -c "import time; print(f'{time.time() - $t_stop:.1f}')")
wait $hold_pid; hold_rc=$?
sed 's/^/    /' "$TMP/hold.out"
[ $hold_rc = 0 ] || fail "one node: SIGTERM should close the open session with 1001"
code=$("${PODMAN[@]}" inspect -f '{{.State.ExitCode}}' $ID-single)
[ "$code" = 0 ] || fail "one node: exit code $code after SIGTERM, expected 0"
log "one node: podman stop (SIGTERM) -> session closed with 1001, exit code 0 after ${t_stop}s"
phase one-node

# ---- configuration by EMBODY_* and a mounted avatars folder ----
mkdir -p "$TMP/avatars"
cp assets/avatars/embody_mixamo_t.glb "$TMP/avatars/"
chmod -R a+rX "$TMP"
P2=$(free_port)
run $ID-config $(publish $P2 9000) -e EMBODY_TICK_RATE=30 -e EMBODY_LOG_FORMAT=json \
  -v "$TMP/avatars:/app/assets/avatars:ro" "$IMAGE" || fail "podman run with a mounted avatars folder failed"
h=$(health http://127.0.0.1:$P2 ok 60) || fail "configured node: /healthz never said ok: $h"
ids=$(curl -s http://127.0.0.1:$P2/api/avatars | python3 -c 'import json,sys; j=json.load(sys.stdin); a=j["avatars"] if isinstance(j,dict) else j; print(",".join(x["id"] for x in a))')
[ "$ids" = embody_mixamo_t ] || fail "configured node: /api/avatars should list only the mounted avatar, got '$ids'"
out=$(python3 docker/ws_probe.py session ws://127.0.0.1:$P2/ws studio) || { echo "$out"; fail "configured node: WebSocket session"; }
grep -q 'tick_rate 30' <<<"$out" || { echo "$out"; fail "configured node: EMBODY_TICK_RATE=30 not applied"; }
# (into a variable first: with pipefail, grep -q quitting early would fail the pipe by SIGPIPE)
config_log=$("${PODMAN[@]}" logs $ID-config 2>&1)
grep -q '^{"time":.*"msg":"embody-server listening' <<<"$config_log" ||
  fail "configured node: EMBODY_LOG_FORMAT=json not applied"
[ "$(container_health $ID-config)" = healthy ] || fail "configured node: HEALTHCHECK failed with EMBODY_PORT=9000"
log "configured node: EMBODY_PORT/TICK_RATE/LOG_FORMAT applied, mounted avatars folder served ($ids), healthy"
"${PODMAN[@]}" rm -f -t 10 $ID-config >/dev/null 2>>"$W/podman.err"
phase config

# ---- uploads kept in the /app/data volume ----
"${PODMAN[@]}" volume rm -f $ID-data >/dev/null 2>&1
P5=$(free_port)
run $ID-up1 $(publish $P5) -v $ID-data:/app/data "$IMAGE" || fail "podman run with a data volume failed"
h=$(health http://127.0.0.1:$P5 ok 60) || fail "uploads: /healthz never said ok: $h"
up=$(curl -s -w '\n%{http_code}' -H 'Content-Type: model/gltf-binary' --data-binary @assets/avatars/kaykit_knight.glb \
  "http://127.0.0.1:$P5/api/avatars?name=Kept")
[ "$(tail -1 <<<"$up")" = 201 ] || fail "uploads: POST /api/avatars answered $(tail -1 <<<"$up"): $(head -c 300 <<<"$up")"
up_id=$(head -1 <<<"$up" | python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
"${PODMAN[@]}" rm -f -t 10 $ID-up1 >/dev/null 2>>"$W/podman.err"
run $ID-up2 $(publish $P5) -v $ID-data:/app/data "$IMAGE" || fail "podman run of a second container on the data volume failed"
h=$(health http://127.0.0.1:$P5 ok 60) || fail "uploads: the second container's /healthz never said ok: $h"
kept=$(curl -s http://127.0.0.1:$P5/api/avatars | python3 -c "import json,sys; print(sum(1 for a in json.load(sys.stdin) if a['id'] == '$up_id' and a.get('name') == 'Kept'))")
[ "$kept" = 1 ] || fail "uploads: the upload $up_id is not listed by a new container on the same volume"
code=$(http_code "http://127.0.0.1:$P5/avatars/$up_id"); [ "$code" = 200 ] || fail "uploads: GET /avatars/$up_id answered $code"
log "uploads: an upload (201, $up_id) is listed and served by a new container on the same /app/data volume"
"${PODMAN[@]}" rm -f -t 10 $ID-up2 >/dev/null 2>>"$W/podman.err"
"${PODMAN[@]}" volume rm -f $ID-data >/dev/null 2>&1
phase uploads

# ---- cluster: Redis and two nodes (on a podman network, or host networking with distinct ports) ----
N1=$(free_port); N2=$(free_port)
if [ $NETMODE = bridge ]; then
  "${PODMAN[@]}" network create "$NET" >/dev/null || fail "podman network create failed"
  run $ID-redis --network "$NET" --network-alias redis "$REDIS_IMAGE" || fail "podman run of Redis failed"
  REDIS=redis:6379 NODE_NET=(--network "$NET")
else
  RP=$(free_port)
  run $ID-redis --network host "$REDIS_IMAGE" redis-server --bind 127.0.0.1 --port $RP --save '' --appendonly no ||
    fail "podman run of Redis failed"
  REDIS=127.0.0.1:$RP NODE_NET=()
fi
for i in 1 2; do
  port=$([ $i = 1 ] && echo $N1 || echo $N2)
  run $ID-node$i "${NODE_NET[@]}" $(publish $port) -e EMBODY_REDIS=$REDIS -e EMBODY_LEASE_MS=3000 \
    -e EMBODY_PUBLIC_URL=ws://127.0.0.1:$port/ws -e EMBODY_NODE_ID=node$i "$IMAGE" || fail "podman run of node $i failed"
done
for port in $N1 $N2; do
  h=$(health http://127.0.0.1:$port ok 60) || fail "cluster: node on $port never said ok: $h"
  grep -q '"redis":"up"' <<<"$h" || fail "cluster: node on $port does not see Redis: $h"
done
log "cluster: both nodes ok with Redis up"
python3 docker/ws_probe.py redirect ws://127.0.0.1:$N1/ws ws://127.0.0.1:$N2/ws "room-$$" | sed 's/^/    /'
[ "${PIPESTATUS[0]}" = 0 ] || fail "cluster: redirect from node 2 to node 1"
"${PODMAN[@]}" stop -t 2 $ID-redis >/dev/null 2>>"$W/podman.err"
h=$(health http://127.0.0.1:$N1 degraded 30) || fail "cluster: Redis stopped, node 1 should say degraded: $h"
[ "$(container_health $ID-node1)" = healthy ] || fail "cluster: degraded node 1 should stay healthy"
"${PODMAN[@]}" start $ID-redis >/dev/null || fail "cluster: Redis did not start again"
h=$(health http://127.0.0.1:$N1 ok 30) || fail "cluster: Redis back, node 1 should say ok again: $h"
log "cluster: Redis stopped -> degraded (container still healthy), started -> ok"
phase cluster

# ---- compose.yaml: the README's cluster, as written (Redis + node1 on 8081 + node2 on 8082) ----
port_free() { python3 -c 'import socket,sys; s=socket.socket(); s.bind(("0.0.0.0",int(sys.argv[1])))' "$1" 2>/dev/null; }
if [ "${EMBODY_TEST_COMPOSE:-1}" = 0 ]; then log "compose skipped: EMBODY_TEST_COMPOSE=0"
elif ! command -v podman-compose >/dev/null; then log "compose skipped: podman-compose is not installed (apt-get install podman-compose)"
elif [ $NETMODE != bridge ]; then log "compose skipped: it needs bridge networking"
elif ! port_free 8081 || ! port_free 8082; then log "compose skipped: port 8081 or 8082 is in use"
else
  # compose.yaml names embody-server:latest and redis:7-bookworm: the image just built, and the
  # registry's Redis when it was pulled, else the local Debian one (podman finds short names in localhost/).
  "${PODMAN[@]}" tag "$IMAGE" localhost/embody-server:latest
  "${PODMAN[@]}" image exists docker.io/library/redis:7-bookworm || "${PODMAN[@]}" tag "$REDIS_IMAGE" localhost/redis:7-bookworm
  PROJECT=$ID-compose
  COMPOSE=(podman-compose -p "$PROJECT" -f docker/compose.yaml)
  compose_down() { "${COMPOSE[@]}" down -t 5 >>"$W/compose.log" 2>&1; }
  : > "$W/compose.log"
  "${COMPOSE[@]}" up -d --no-build >>"$W/compose.log" 2>&1 || { compose_down; tail -20 "$W/compose.log"; fail "podman-compose up failed"; }
  for port in 8081 8082; do
    h=$(health http://127.0.0.1:$port ok 90) || { compose_down; fail "compose: node on $port never said ok: $h (log: $W/compose.log)"; }
    grep -q '"redis":"up"' <<<"$h" || { compose_down; fail "compose: node on $port does not see Redis: $h"; }
  done
  out=$(python3 docker/ws_probe.py redirect ws://127.0.0.1:8081/ws ws://127.0.0.1:8082/ws "compose-$$") ||
    { echo "$out"; compose_down; fail "compose: redirect from node2 to node1"; }
  sed 's/^/    /' <<<"$out"
  compose_down
  log "compose: podman-compose up of docker/compose.yaml -> Redis and both nodes ok, node2 redirects to node1, down"
  phase compose
fi

total=$(($(date +%s) - T0))
echo "docker/test.sh: PASSED in ${total}s (${TIMES[*]})"
