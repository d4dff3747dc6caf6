// The shared corpus loaded once per test binary, and the score printout used by the tests.
#pragma once

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "classification_score.hpp"
#include <embody/avatar/gltf_loader.hpp>
#include "test_paths.hpp"

namespace embody::test {

struct CorpusAvatar {
  std::filesystem::path path;
  std::string stem;   // the label's name
  Skeleton skeleton;
};

// Every avatar of ../shared/corpus/avatars, loaded once; empty without the corpus.
inline const std::vector<CorpusAvatar>& corpus_avatars() {
  static const std::vector<CorpusAvatar> avatars = [] {
    std::vector<CorpusAvatar> out;
    auto dir = corpus_dir();
    if (!dir) return out;
    for (const auto& f : avatar_files(*dir / "avatars")) out.push_back({f, label_stem(f), load_skeleton(f.string())});
    return out;
  }();
  return avatars;
}

inline void print_score(const std::string& what, const Score& s) {
  std::printf("[%s] per-slot: body %.1f%% (%d/%d), fingers %.1f%% (%d/%d), all %.1f%%; fully right %d/%d (%.1f%%); "
              "side swaps %d; wrong verdicts %d; extra slots %d\n",
              what.c_str(), s.body_pct(), s.body_ok, s.body, s.finger_pct(), s.fingers_ok, s.fingers, s.all_pct(),
              s.rigs_ok, s.rigs, s.rig_pct(), s.swaps, s.verdict_wrong, s.fp);
  for (const auto& r : s.rows) std::printf("    %s\n", r.c_str());
  std::fflush(stdout);
}

}  // namespace embody::test
