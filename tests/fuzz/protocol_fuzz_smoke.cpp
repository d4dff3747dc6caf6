// Runs the fuzz target (protocol_fuzz.cpp) on deterministic mutations of the golden vectors, so
// every build, not only a clang one, exercises the decoders on damaged input.
//   protocol_fuzz_smoke VECTORS.json ITERATIONS
//   protocol_fuzz_smoke VECTORS.json --write-seeds DIR   the golden vectors as one file each: the
//                                                       seed corpus of the libFuzzer target
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "golden_json.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

int main(int argc, char** argv) {
  if (argc != 3 && !(argc == 4 && std::string(argv[2]) == "--write-seeds")) {
    std::fprintf(stderr, "usage: protocol_fuzz_smoke VECTORS.json ITERATIONS | --write-seeds DIR\n");
    return 2;
  }
  std::ifstream in(argv[1]);
  if (!in) {
    std::fprintf(stderr, "cannot open %s\n", argv[1]);
    return 1;
  }
  const auto doc = nlohmann::json::parse(in);
  std::vector<std::vector<uint8_t>> seeds;
  for (const char* section : {"poses", "bad_poses", "snapshots", "bad_snapshots", "voice_frames", "bad_voice_frames",
                              "voice_snapshots"})
    for (const auto& v : doc[section])
      seeds.push_back(embody::protocol::golden::from_hex(v["hex"].get<std::string>()));
  for (const char* section : {"client_messages", "client_errors", "server_messages"})
    for (const auto& v : doc[section]) {
      const std::string text = v["text"];
      seeds.emplace_back(text.begin(), text.end());
    }
  if (argc == 4) {
    const std::filesystem::path dir = argv[3];
    std::filesystem::create_directories(dir);
    for (size_t i = 0; i < seeds.size(); ++i) {
      std::ofstream out(dir / ("golden-" + std::to_string(i)), std::ios::binary);
      out.write(reinterpret_cast<const char*>(seeds[i].data()), std::streamsize(seeds[i].size()));
      if (!out) {
        std::fprintf(stderr, "cannot write %s\n", (dir / ("golden-" + std::to_string(i))).c_str());
        return 1;
      }
    }
    std::printf("%zu seeds written to %s\n", seeds.size(), dir.c_str());
    return 0;
  }
  const long iterations = std::stol(argv[2]);
  std::mt19937 rng(1234);
  auto pick = [&](size_t n) { return std::uniform_int_distribution<size_t>(0, n - 1)(rng); };
  const char* json_bits[] = {"{", "}",  "[",    "]",     "\"", ":",
                             ",", "\\", "null", "1e309", "-0", "\xff"};
  for (long i = 0; i < iterations; ++i) {
    std::vector<uint8_t> b = seeds[pick(seeds.size())];
    const size_t edits = 1 + pick(4);
    for (size_t k = 0; k < edits; ++k) {
      switch (pick(6)) {
        case 0:  // flip a bit
          if (!b.empty()) b[pick(b.size())] ^= uint8_t(1u << pick(8));
          break;
        case 1:  // set a byte
          if (!b.empty()) b[pick(b.size())] = uint8_t(pick(256));
          break;
        case 2:  // truncate
          if (!b.empty()) b.resize(pick(b.size()));
          break;
        case 3:  // append
          b.push_back(uint8_t(pick(256)));
          break;
        case 4: {  // insert a JSON token
          const std::string t = json_bits[pick(std::size(json_bits))];
          b.insert(b.begin() + long(pick(b.size() + 1)), t.begin(), t.end());
          break;
        }
        case 5:  // a float's bytes become NaN, infinity or huge
          if (b.size() >= 12) {
            const uint32_t specials[] = {0x7fc00000u, 0x7f800000u, 0xff800000u, 0x7f7fffffu,
                                         0x80000000u};
            const uint32_t v = specials[pick(std::size(specials))];
            const size_t at = 8 + 4 * pick((b.size() - 8) / 4);
            for (int j = 0; j < 4 && at + j < b.size(); ++j) b[at + j] = uint8_t(v >> (8 * j));
          }
          break;
      }
    }
    LLVMFuzzerTestOneInput(b.data(), b.size());
  }
  std::printf("%ld mutated inputs from %zu seeds: no crash, every property held\n", iterations,
              seeds.size());
  return 0;
}
