#!/usr/bin/env bash
# Seed corpus for the fuzz targets, from real inputs:
#   make_seeds.sh OUT_DIR SOURCE_DIR [HOSTILE_DIR]
# OUT_DIR/gltf: the default avatars, corpus avatars under 400 KB, two small hand-written glTFs, the
#               Khronos glTF-Validator's test assets (corpus/gltf-validator) and the hostile-file
#               corpus's files under 1 MB (HOSTILE_DIR, made by tests/hostile/make_hostile.py).
# OUT_DIR/bvh:  each corpus clip cut to its hierarchy and 4 frames, and a small hand-written clip.
# OUT_DIR/http: requests for every route, traversal attempts, an upgrade, pipelining, a body.
# The corpus is $EMBODY_CORPUS, else SOURCE_DIR/../shared/corpus; without it only the default
# avatars and the hand-written seeds are used.
set -euo pipefail
out=$1
src=$2
hostile=${3:-}
corpus=${EMBODY_CORPUS:-$src/../shared/corpus}
rm -rf "$out"
mkdir -p "$out/gltf" "$out/bvh" "$out/http"

cp "$src"/assets/avatars/*.glb "$out/gltf/"
if [ -d "$corpus/avatars" ]; then
  find "$corpus/avatars" -maxdepth 1 -type f \( -name '*.glb' -o -name '*.vrm' \) -size -400k \
    -exec cp {} "$out/gltf/" \;
fi
# The validator's assets share names across folders: each is named after its path.
if [ -d "$corpus/gltf-validator" ]; then
  (cd "$corpus/gltf-validator" && find . -type f \( -name '*.gltf' -o -name '*.glb' \) -size -400k) |
    while read -r f; do cp "$corpus/gltf-validator/$f" "$out/gltf/validator_$(echo "${f#./}" | tr / _)"; done
fi
if [ -n "$hostile" ] && [ -d "$hostile" ]; then
  find "$hostile" -maxdepth 1 -type f \( -name '*.gltf' -o -name '*.glb' -o -name '*.vrm' \) -size -1024k |
    while read -r f; do cp "$f" "$out/gltf/hostile_$(basename "$f")"; done
fi
# A node tree with no buffers at all, and one with an embedded (data:) buffer and a skin.
cat > "$out/gltf/tree.gltf" <<'JSON'
{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],
 "nodes":[{"name":"Hips","children":[1,4,6],"translation":[0,1,0]},{"name":"Spine","children":[2],"translation":[0,0.2,0]},
  {"name":"Neck","children":[3],"translation":[0,0.3,0]},{"name":"Head","translation":[0,0.1,0]},
  {"name":"LeftUpLeg","children":[5],"translation":[0.1,-0.05,0]},{"name":"LeftLeg","translation":[0,-0.45,0]},
  {"name":"RightUpLeg","matrix":[1,0,0,0,0,1,0,0,0,0,1,0,-0.1,-0.05,0,1]}]}
JSON
cat > "$out/gltf/skin.gltf" <<'JSON'
{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0,2]}],
 "nodes":[{"name":"root","children":[1]},{"name":"bone","translation":[0,1,0]},{"name":"mesh","mesh":0,"skin":0}],
 "skins":[{"joints":[0,1],"inverseBindMatrices":1}],
 "meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],
 "buffers":[{"byteLength":164,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAAAAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAAAAAAIA/AACAPwAAAAAAAAAAAAAAAAAAAAAAAIA/AAAAAAAAAAAAAAAAAAAAAAAAgD8AAAAAAAAAAAAAgL8AAAAAAACAPwAAAAA="}],
 "bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":36},{"buffer":0,"byteOffset":36,"byteLength":128}],
 "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]},
  {"bufferView":1,"componentType":5126,"count":2,"type":"MAT4"}]}
JSON

if [ -d "$corpus/motions" ]; then
  for f in "$corpus"/motions/*.bvh; do
    [ -f "$f" ] || continue
    # The hierarchy as it is, then MOTION with 4 frames (the Frames: line rewritten to match).
    awk 'BEGIN{m=0; n=0}
         /^MOTION/{m=1; print; next}
         m==0{print; next}
         /^Frames:/{print "Frames: 4"; next}
         /^Frame Time:/{print; next}
         {if (n<4) print; n++}' "$f" > "$out/bvh/$(basename "$f")"
  done
fi
printf 'HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n\tJOINT Chest\n\t{\n\t\tOFFSET 0 5 0\n\t\tCHANNELS 3 Xrotation Yrotation Zrotation\n\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 3 0\n\t\t}\n\t}\n}\nMOTION\nFrames: 2\nFrame Time: 0.0333333\n0 35 0 0 0 0 0 0 0\n1 35 0 10 20 30 5 -5 90\n' \
  > "$out/bvh/small.bvh"
printf 'HIERARCHY\r\nROOT a\r\n{\r\n OFFSET 1 2 3\r\n CHANNELS 3 Zposition Xrotation Yposition\r\n}\r\nMOTION\r\nFrames: 1\r\nFrame Time: 0.01\r\n1 2 3\r\n' \
  > "$out/bvh/crlf.bvh"

h=$out/http
req() { printf "$2" > "$h/$1"; }
req root        'GET / HTTP/1.1\r\nHost: localhost\r\n\r\n'
req health      'GET /healthz HTTP/1.1\r\nHost: localhost\r\n\r\n'
req metrics     'GET /metrics HTTP/1.1\r\nHost: localhost\r\nAccept: */*\r\n\r\n'
req catalog     'GET /api/avatars?x=1 HTTP/1.1\r\nHost: localhost\r\n\r\n'
req avatar      'GET /avatars/embody_mixamo_t HTTP/1.1\r\nHost: localhost\r\n\r\n'
req avatar_head 'HEAD /avatars/embody_blender_a HTTP/1.0\r\n\r\n'
req avatar_file 'GET /avatars/embody_mixamo_t/LICENSE.md HTTP/1.1\r\nHost: a\r\n\r\n'
req web_js      'GET /js/ HTTP/1.1\r\nHost: a\r\nConnection: close\r\n\r\n'
req style       'GET /style.css HTTP/1.1\r\nHost: a\r\n\r\n'
req protocol    'GET /protocol/embody-protocol.js HTTP/1.1\r\nHost: a\r\n\r\n'
req node        'GET /node_modules/three/package.json HTTP/1.1\r\nHost: a\r\n\r\n'
req dots        'GET /../../etc/passwd HTTP/1.1\r\nHost: a\r\n\r\n'
req encoded     'GET /%%2e%%2e/%%2e%%2e/etc/passwd HTTP/1.1\r\nHost: a\r\n\r\n'
req avatar_dots 'GET /avatars/embody_mixamo_t/../../../etc/passwd HTTP/1.1\r\nHost: a\r\n\r\n'
req node_dots   'GET /node_modules/..%%2f..%%2fserver/main.cpp HTTP/1.1\r\nHost: a\r\n\r\n'
req nul         'GET /index.html%%00.png HTTP/1.1\r\nHost: a\r\n\r\n'
req post        'POST /api/avatars HTTP/1.1\r\nHost: a\r\nContent-Length: 5\r\n\r\nhello'
req chunked     'PUT /x HTTP/1.1\r\nHost: a\r\nTransfer-Encoding: chunked\r\n\r\n5\r\nhello\r\n0\r\n\r\n'
req upgrade     'GET /ws HTTP/1.1\r\nHost: a\r\nConnection: Upgrade\r\nUpgrade: websocket\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\nOrigin: http://localhost:8080\r\n\r\n'
req upgrade_not 'GET /metrics HTTP/1.1\r\nHost: a\r\nConnection: Upgrade\r\nUpgrade: websocket\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n'
req pipelined   'GET /healthz HTTP/1.1\r\nHost: a\r\n\r\nHEAD /index.html HTTP/1.1\r\nHost: a\r\n\r\nGET /api/avatars HTTP/1.1\r\nHost: a\r\n\r\n'
touch "$out/stamp"
