// Time to load each corpus avatar (parse, validate, world transforms, weights, bounds).
#include <benchmark/benchmark.h>

#include <embody/avatar/gltf_loader.hpp>
#include "test_paths.hpp"

namespace {

void BM_LoadAvatar(benchmark::State& state, std::string path) {
  for (auto _ : state) {
    auto sk = embody::load_skeleton(path);
    benchmark::DoNotOptimize(sk.nodes.data());
  }
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  auto corpus = embody::test::corpus_dir();
  if (!corpus) {
    std::fprintf(stderr, "%s\n", embody::test::corpus_missing_message().c_str());
    return 0;
  }
  for (const auto& f : embody::test::avatar_files(*corpus / "avatars")) {
    auto name = f.parent_path().filename() == "avatars" ? f.filename().string() : f.parent_path().filename().string();
    benchmark::RegisterBenchmark(("load/" + name).c_str(), BM_LoadAvatar, f.string())->Unit(benchmark::kMillisecond);
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
