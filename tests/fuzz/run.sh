#!/usr/bin/env bash
# Builds the libFuzzer targets with clang (ASan + UBSan, the whole project instrumented for
# coverage) in their own build folder, then runs each for SECONDS.
#   tests/fuzz/run.sh SECONDS [gltf|bvh|http ...]
# Build folder: $EMBODY_FUZZ_BUILD, default <checkout>/build-fuzz. Per target it keeps
#   fuzz/<t>/corpus/     inputs libFuzzer found (grows run after run; the seeds are read too)
#   fuzz/<t>/crash-*     reproducers of any crash, leak, timeout (run: bin/<t>_fuzz FILE)
#   fuzz/<t>/log.txt     the run's log; the summary line per target is printed at the end.
# The corpus (EMBODY_CORPUS, else ../shared/corpus) feeds the seeds when present.
# Exit status: 0 when no target found anything.
set -euo pipefail
seconds=${1:?usage: run.sh SECONDS [gltf|bvh|http ...]}
shift
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(gltf bvh http)
src=$(cd "$(dirname "$0")/../.." && pwd)
build=${EMBODY_FUZZ_BUILD:-$src/build-fuzz}
jobs=${EMBODY_FUZZ_JOBS:-2}

if [ ! -f "$build/build.ninja" ]; then
  cmake -S "$src" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
    -DCMAKE_CXX_FLAGS="-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer" \
    -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined"
fi
names=()
for t in "${targets[@]}"; do names+=("${t}_fuzz"); done
cmake --build "$build" --target "${names[@]}" -- -j"$jobs"

status=0
summary=()
for t in "${targets[@]}"; do
  dir=$build/fuzz/$t
  mkdir -p "$dir/corpus"
  dict=$src/tests/fuzz/$t.dict
  echo "== $t: ${seconds}s"
  set +e
  "$build/bin/${t}_fuzz" -max_total_time="$seconds" -timeout=30 -rss_limit_mb=2048 -print_final_stats=1 \
    -dict="$dict" -artifact_prefix="$dir/" "$dir/corpus" "$build/tests/fuzz/seeds/$t" >"$dir/log.txt" 2>&1
  rc=$?
  set -e
  execs=$(grep -o 'stat::number_of_executed_units: [0-9]*' "$dir/log.txt" | awk '{print $2}' | tail -1)
  cov=$(grep -oE '(cov|ft): [0-9]+' "$dir/log.txt" | tail -2 | tr '\n' ' ')
  crashes=$(ls "$dir" | grep -cE '^(crash|leak|timeout|oom|slow-unit)-' || true)
  corpus=$(ls "$dir/corpus" | wc -l)
  line="$t: exit $rc, ${execs:-?} executions in ${seconds}s, ${cov:-cov ?}, corpus $corpus, artifacts $crashes"
  summary+=("$line")
  echo "$line"
  if [ $rc -ne 0 ]; then
    status=1
    grep -m1 -A12 -E 'ERROR: (AddressSanitizer|libFuzzer)|runtime error|fuzz property failed' "$dir/log.txt" || true
  fi
done
echo
printf '%s\n' "${summary[@]}"
exit $status
