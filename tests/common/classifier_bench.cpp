// Classification time per avatar (target: under 1 ms for a 200-joint rig, Release): every corpus
// avatar with both strategies, and a 200-joint rig (a Mixamo body with a 135-bone face and hair).
#include <benchmark/benchmark.h>

#include <cstdio>
#include <string>

#include <embody/recognize/classifier.hpp>
#include <embody/eval/seed_classifier.hpp>
#include "classifier_corpus.hpp"

namespace {

using namespace embody;

// Adds `extra` weighted joints under the head in short chains (face and hair bones).
Skeleton with_extra_joints(Skeleton sk, int head, int extra) {
  int parent = head;
  for (int i = 0; i < extra; ++i) {
    if (i % 5 == 0) parent = head;
    SkeletonNode n;
    n.name = "face_" + std::to_string(i);
    n.parent = parent;
    n.is_joint = true;
    n.weighted = 1;
    n.rest.translation = vec3(0.01f * float(i % 7 - 3), 0.01f, 0.01f);
    n.rest_local = n.rest.matrix();
    int id = static_cast<int>(sk.nodes.size());
    sk.nodes[parent].children.push_back(id);
    sk.nodes.push_back(n);
    if (!sk.skins.empty()) sk.skins[0].joints.push_back(id);
    parent = id;
  }
  sk.update_world();
  return sk;
}

void classify_bench(benchmark::State& state, const Skeleton* sk, Strategy strategy) {
  for (auto _ : state) {
    HumanoidMap m = classify(*sk, strategy);
    benchmark::DoNotOptimize(m);
  }
  state.counters["joints"] = double(sk->joint_count());
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  const auto& avatars = test::corpus_avatars();
  static Skeleton big;
  if (avatars.empty()) {
    std::fprintf(stderr, "%s\n", test::corpus_missing_message().c_str());
  } else {
    for (const auto& a : avatars) {
      benchmark::RegisterBenchmark(("classify_full/" + a.stem).c_str(), classify_bench, &a.skeleton, Strategy::full)
          ->Unit(benchmark::kMicrosecond);
      benchmark::RegisterBenchmark(("classify_seed/" + a.stem).c_str(), classify_bench, &a.skeleton, Strategy::seed)
          ->Unit(benchmark::kMicrosecond);
    }
    for (const auto& a : avatars) {
      if (a.stem != "mixamo_xbot_runxaway") continue;
      int head = -1;
      for (size_t i = 0; i < a.skeleton.nodes.size(); ++i)
        if (a.skeleton.nodes[i].name == "mixamorig:Head") head = static_cast<int>(i);
      if (head < 0) break;
      big = with_extra_joints(a.skeleton, head, 200 - static_cast<int>(a.skeleton.joint_count()));
      benchmark::RegisterBenchmark("classify_full/200_joints", classify_bench, &big, Strategy::full)
          ->Unit(benchmark::kMicrosecond);
      benchmark::RegisterBenchmark("classify_seed/200_joints", classify_bench, &big, Strategy::seed)
          ->Unit(benchmark::kMicrosecond);
    }
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
