// The baseline IK solver (common/eval/baseline_solver.cpp: the simple solver the project started from), kept to
// measure the full solver against: by the IK tests and benchmarks and by `embody-avatar ik-eval
// --solver baseline`. The server uses solve() without a Solver (common/ik/solver.hpp).
#pragma once

#include <embody/ik/solver.hpp>

namespace embody {

enum class Solver { full, baseline };

// As solve() (common/ik/solver.hpp), with the solver chosen: `full` is solve() itself.
void solve(const IkRig& rig, Solver solver, const Calibration& calibration,
           const TrackingFrame& tracking, IkState& state, float dt, IkOutput& out);

}  // namespace embody
