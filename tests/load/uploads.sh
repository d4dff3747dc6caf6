#!/usr/bin/env bash
# The upload benchmark (issue 26): every corpus avatar uploaded to a fresh server, one after
# another, timed from the request to its answer (curl's time_total: body sent, loaded, 201), and
# the server's resident memory before, after and at its peak; then, when given, every file of a
# hostile corpus the same way. By hand, not a test: the figures go into the closing note.
#   tests/load/uploads.sh [SERVER_BINARY] [HOSTILE_DIR]
# SERVER_BINARY defaults to build/bin/embody-server (to compare, point it at an older build's).
# A .gltf with files beside it is uploaded with its buffers embedded as data: URIs, as an upload
# must be. Prints one line per file (status, ms, size) and a summary; writes build/load/uploads.json.
set -euo pipefail
cd "$(dirname "$0")/../.."
server=${1:-build/bin/embody-server}
hostile=${2:-}
corpus=${EMBODY_CORPUS:-$(cd .. && pwd)/shared/corpus}
work=$(mktemp -d)
trap 'kill "$pid" 2>/dev/null || true; rm -rf "$work"' EXIT

# The upload bodies: .glb and .vrm as they are, each .gltf (top level or scene.gltf in a folder)
# with its buffers embedded.
python3 - "$corpus/avatars" "$work/bodies" <<'PY'
import base64, json, os, sys
src, out = sys.argv[1], sys.argv[2]
os.makedirs(out)
for name in sorted(os.listdir(src)):
    path = os.path.join(src, name)
    if os.path.isdir(path):
        path = os.path.join(path, "scene.gltf")
        if not os.path.exists(path):
            continue
    if path.endswith((".glb", ".vrm")):
        os.symlink(path, os.path.join(out, name))
    elif path.endswith(".gltf"):
        doc = json.load(open(path))
        for b in doc.get("buffers", []):
            uri = b.get("uri", "")
            if uri and not uri.startswith("data:"):
                data = open(os.path.join(os.path.dirname(path), uri), "rb").read()
                b["uri"] = "data:application/octet-stream;base64," + base64.b64encode(data).decode()
        open(os.path.join(out, name.replace(".gltf", "") + ".gltf"), "w").write(json.dumps(doc))
PY

"$server" --host 127.0.0.1 --port 0 --port-file "$work/port" --data "$work/data" --uploads-per-minute 100000 \
  --max-uploads 100000 --log-level warn 2>"$work/server.log" &
pid=$!
for _ in $(seq 200); do [ -s "$work/port" ] && break; sleep 0.05; done
port=$(cat "$work/port")
rss() { awk -v k="$1:" '$1 == k {print $2}' "/proc/$pid/status"; }
rss_before=$(rss VmRSS)

# upload DIR LABEL: every file of DIR; one line each, then "LABEL: ..." with the 2xx times.
upload_all() {
  local dir=$1 label=$2 times=()
  for f in "$dir"/*; do
    [ -f "$f" ] || continue
    local out
    out=$(curl -s -o "$work/answer" -w '%{http_code} %{time_total}' -H 'Content-Type: application/octet-stream' \
      --data-binary @"$f" "http://127.0.0.1:$port/api/avatars" || echo "000 0")
    local code=${out% *} secs=${out#* }
    local ms
    ms=$(awk -v s="$secs" 'BEGIN {printf "%.1f", s * 1000}')
    printf '%-60s %s %8s ms %10s bytes %s\n' "$(basename "$f")" "$code" "$ms" "$(stat -L -c %s "$f")" \
      "$(head -c 160 "$work/answer" | tr -d '\n' | sed -n 's/.*"code":"\([a-z_]*\)".*/\1/p')"
    echo "$code $ms" >>"$work/$label.times"
  done
  sort -k2 -n "$work/$label.times" | awk -v label="$label" '
    { n++; code[$1]++; if ($1 ~ /^2/) { ok[++m] = $2 } if ($2 > worst) worst = $2 }
    END {
      printf "%s: %d files,", label, n; for (c in code) printf " %s x%d", c, code[c]
      if (m) printf "; 2xx median %.1f ms, max %.1f ms", ok[int((m + 1) / 2)], ok[m]
      printf "; slowest answer %.1f ms\n", worst
    }'
}
upload_all "$work/bodies" corpus
if [ -n "$hostile" ]; then upload_all "$hostile" hostile; fi
kill -0 "$pid" 2>/dev/null || { echo "the server died; its log:"; cat "$work/server.log"; exit 1; }
echo "server resident memory: before ${rss_before} kB, after $(rss VmRSS) kB, peak $(rss VmHWM) kB"
mkdir -p build/load
awk '{print}' "$work"/*.times >/dev/null
printf '{"server": "%s", "rss_before_kb": %s, "rss_after_kb": %s, "rss_peak_kb": %s}\n' "$server" "$rss_before" \
  "$(rss VmRSS)" "$(rss VmHWM)" >build/load/uploads.json
