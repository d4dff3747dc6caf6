#!/usr/bin/env bash
# Builds the libFuzzer targets with clang (ASan + UBSan, the whole project instrumented for
# coverage) in their own build folder, then runs each for SECONDS.
#   tests/fuzz/run.sh SECONDS [gltf|bvh|http|protocol ...]
# protocol: pose frames, snapshots, client and server control JSON (tests/fuzz/protocol_fuzz.cpp),
# seeded with the golden vectors.
# Build folder: $EMBODY_FUZZ_BUILD, default <checkout>/build-fuzz. Per target it keeps
#   fuzz/<t>/corpus/     inputs libFuzzer found (grows run after run; the seeds are read too)
#   fuzz/<t>/crash-*     reproducers of any crash, leak, timeout (run: bin/<t>_fuzz FILE)
#   fuzz/<t>/log.txt     the run's log; the summary line per target is printed at the end.
# The corpus (EMBODY_CORPUS, else ../shared/corpus) feeds the seeds when present.
# Exit status: 0 when no target found anything.
set -euo pipefail
seconds=${1:?usage: run.sh SECONDS [gltf|bvh|http|protocol ...]}
shift
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(gltf bvh http protocol)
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
for t in "${targets[@]}"; do [ "$t" != protocol ] || names+=(protocol_fuzz_smoke); done
cmake --build "$build" --target "${names[@]}" -- -j"$jobs"
for t in "${targets[@]}"; do
  [ "$t" = protocol ] || continue
  "$build/bin/protocol_fuzz_smoke" "$src/protocol/golden/vectors.json" --write-seeds "$build/tests/fuzz/seeds/protocol" >/dev/null
done

run_one() {
  local t=$1 dir=$build/fuzz/$1
  mkdir -p "$dir/corpus"
  UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1} \
    "$build/bin/${t}_fuzz" -max_total_time="$seconds" -timeout=30 -rss_limit_mb=2048 -print_final_stats=1 \
    -dict="$src/tests/fuzz/$t.dict" -artifact_prefix="$dir/" "$dir/corpus" "$build/tests/fuzz/seeds/$t" \
    >"$dir/log.txt" 2>&1
  echo $? >"$dir/exit"
}

# EMBODY_FUZZ_PARALLEL=1 runs the targets at the same time (same wall time for all of them).
if [ "${EMBODY_FUZZ_PARALLEL:-0}" = 1 ]; then
  echo "== ${targets[*]}: ${seconds}s each, in parallel"
  for t in "${targets[@]}"; do run_one "$t" & done
  wait
else
  for t in "${targets[@]}"; do
    echo "== $t: ${seconds}s"
    run_one "$t"
  done
fi

status=0
for t in "${targets[@]}"; do
  dir=$build/fuzz/$t
  rc=$(cat "$dir/exit")
  execs=$(grep -ao 'stat::number_of_executed_units: [0-9]*' "$dir/log.txt" | awk '{print $2}' | tail -1)
  cov=$(grep -aoE '(cov|ft): [0-9]+' "$dir/log.txt" | tail -2 | tr '\n' ' ')
  artifacts=$(ls "$dir" | grep -cE '^(crash|leak|timeout|oom|slow-unit)-' || true)
  corpus=$(ls "$dir/corpus" | wc -l)
  echo "$t: exit $rc, ${execs:-?} executions in ${seconds}s, ${cov:-cov ?}, corpus $corpus, artifacts $artifacts"
  if [ "$rc" != 0 ]; then
    status=1
    grep -a -m1 -A14 -E 'ERROR: (AddressSanitizer|LeakSanitizer|libFuzzer)|runtime error|fuzz property failed' \
      "$dir/log.txt" || true
  fi
done
exit $status
