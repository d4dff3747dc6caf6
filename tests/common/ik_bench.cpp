// One full IK solve for a 22-slot avatar (all 21 body slots present), as on the tick path.
#include <benchmark/benchmark.h>

#include <cmath>

#include <embody/eval/baseline_solver.hpp>
#include <embody/ik/rig.hpp>
#include <embody/ik/solver.hpp>
#include "ik_test_rigs.hpp"

namespace {

void run(benchmark::State& state, embody::Solver solver) {
  using namespace embody;
  test::TestRig r = test::make_test_rig({});
  IkRig rig(r.skeleton, r.map);
  if (!rig.valid()) {
    state.SkipWithError(rig.error().c_str());
    return;
  }
  Calibration cal;
  IkState st;
  IkOutput out;
  TrackingFrame f;
  f.head.valid = f.left.valid = f.right.valid = true;
  float t = 0.0f;
  for (auto _ : state) {
    // A moving user: head sways, hands circle, the body turns slowly (steps happen).
    t += 1.0f / 72.0f;
    f.head.position = vec3(0.3f * std::sin(0.5f * t), 1.55f + 0.1f * std::sin(t), 0.2f * std::cos(0.3f * t));
    f.head.rotation = glm::angleAxis(0.8f * std::sin(0.2f * t), vec3(0, 1, 0));
    f.left.position = f.head.position + vec3(-0.3f + 0.2f * std::sin(2 * t), -0.4f + 0.2f * std::cos(2 * t), -0.3f);
    f.right.position = f.head.position + vec3(0.3f + 0.2f * std::cos(2 * t), -0.4f + 0.2f * std::sin(2 * t), -0.3f);
    f.left.rotation = glm::angleAxis(std::sin(t), vec3(0, 0, 1));
    f.right.rotation = glm::angleAxis(std::cos(t), vec3(1, 0, 0));
    solve(rig, solver, cal, f, st, 1.0f / 72.0f, out);
    benchmark::DoNotOptimize(out);
  }
}

void BM_IkSolveFull(benchmark::State& state) { run(state, embody::Solver::full); }
void BM_IkSolveBaseline(benchmark::State& state) { run(state, embody::Solver::baseline); }

}  // namespace

BENCHMARK(BM_IkSolveFull)->Unit(benchmark::kMicrosecond)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_IkSolveBaseline)->Unit(benchmark::kMicrosecond)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK_MAIN();
