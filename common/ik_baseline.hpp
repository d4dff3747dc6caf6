// The baseline IK solver (ik_baseline.cpp: the simple solver the project started from), kept to
// measure the full solver against: by the IK tests and benchmarks and by `embody-avatar ik-eval
// --solver baseline`. The server uses solve() without a Solver (ik_solver.hpp).
#pragma once

#include "ik_solver.hpp"

namespace embody {

enum class Solver { full, baseline };

// As solve() (ik_solver.hpp), with the solver chosen: `full` is solve() itself.
void solve(const IkRig& rig, Solver solver, const Calibration& calibration,
           const TrackingFrame& tracking, IkState& state, float dt, IkOutput& out);

}  // namespace embody
