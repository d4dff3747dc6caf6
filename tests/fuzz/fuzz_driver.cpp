// A plain main for a fuzz target, for builds without libFuzzer (gcc): runs the target on every
// seed, then on ITERATIONS deterministic mutations of them (bit flips, byte and integer
// overwrites, truncation, insertion of format tokens, chunk duplication, splicing two seeds), so
// that every build's ctest exercises the target on damaged input.
//   fuzz_driver ITERATIONS SEED_FILE_OR_DIR...
// A crash or a broken property aborts: the input is written to ./fuzz-crash-<n> first.
#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

namespace {

namespace fs = std::filesystem;

std::vector<uint8_t> current;  // the input under test, saved when the target aborts
long current_index = -1;

void on_abort(int sig) {
  const std::string name = "fuzz-crash-" + std::to_string(current_index);
  if (FILE* f = std::fopen(name.c_str(), "wb")) {
    std::fwrite(current.data(), 1, current.size(), f);
    std::fclose(f);
    std::fprintf(stderr, "fuzz_driver: input %ld (%zu bytes) written to %s\n", current_index, current.size(),
                 name.c_str());
  }
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

std::vector<uint8_t> read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), {});
}

// Tokens of the formats the targets read: JSON (glTF), BVH keywords, HTTP syntax.
const char* const kTokens[] = {
    "{", "}", "[", "]", "\"", ":", ",", "null", "-1", "0", "4294967295", "1e39", "-0", "NaN", "\xff\xfe",
    "\"accessors\"", "\"bufferViews\"", "\"buffers\"", "\"nodes\"", "\"children\"", "\"skins\"", "\"joints\"",
    "\"matrix\"", "\"byteOffset\"", "\"byteLength\"", "\"count\"", "\"byteStride\"", "\"uri\"", "\"data:,\"",
    "HIERARCHY", "ROOT", "JOINT", "End Site", "OFFSET", "CHANNELS", "6", "Xrotation", "Zposition", "MOTION",
    "Frames:", "Frame Time:", "\n", "\r\n", "\t", " ",
    "GET ", "HEAD ", "POST ", " HTTP/1.1\r\n", " HTTP/1.0\r\n", "Host: a\r\n", "\r\n\r\n", "/", "..", "%2e", "%2F",
    "%00", "%", "?", "/avatars/", "/node_modules/", "/protocol/", "/ws", "Content-Length: 3\r\n",
    "Transfer-Encoding: chunked\r\n", "Connection: Upgrade\r\nUpgrade: websocket\r\n", "Origin: http://evil\r\n",
};

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s ITERATIONS SEED_FILE_OR_DIR...\n", argv[0]);
    return 2;
  }
  std::vector<std::vector<uint8_t>> seeds;
  for (int i = 2; i < argc; ++i) {
    const fs::path p = argv[i];
    if (fs::is_directory(p)) {
      std::vector<fs::path> files;
      for (const auto& e : fs::recursive_directory_iterator(p))
        if (e.is_regular_file()) files.push_back(e.path());
      std::sort(files.begin(), files.end());
      for (const auto& f : files) seeds.push_back(read_file(f));
    } else if (fs::is_regular_file(p)) {
      seeds.push_back(read_file(p));
    }
  }
  if (seeds.empty()) {
    std::fprintf(stderr, "no seeds found\n");
    return 1;
  }
  std::signal(SIGABRT, on_abort);
  std::signal(SIGSEGV, on_abort);
  const long iterations = std::stol(argv[1]);
  const auto start = std::chrono::steady_clock::now();
  for (size_t i = 0; i < seeds.size(); ++i) {
    current = seeds[i];
    LLVMFuzzerTestOneInput(current.data(), current.size());
  }
  std::mt19937_64 rng(20261213);
  auto pick = [&](size_t n) { return n ? std::uniform_int_distribution<size_t>(0, n - 1)(rng) : 0; };
  for (long i = 0; i < iterations; ++i) {
    current_index = i;
    std::vector<uint8_t> b = seeds[pick(seeds.size())];
    const size_t edits = 1 + pick(6);
    for (size_t k = 0; k < edits; ++k) {
      switch (pick(8)) {
        case 0:
          if (!b.empty()) b[pick(b.size())] ^= uint8_t(1u << pick(8));
          break;
        case 1:
          if (!b.empty()) b[pick(b.size())] = uint8_t(pick(256));
          break;
        case 2:
          if (!b.empty()) b.resize(pick(b.size()));
          break;
        case 3: {  // a little-endian integer that is often a length or an index
          const uint32_t values[] = {0u, 1u, 0x7fffffffu, 0x80000000u, 0xffffffffu, 0xfffffff0u, 0x10000u, 12u};
          const uint32_t v = values[pick(std::size(values))];
          if (b.size() >= 4) {
            const size_t at = pick(b.size() - 3) & ~size_t(3);
            for (int j = 0; j < 4; ++j) b[at + j] = uint8_t(v >> (8 * j));
          }
          break;
        }
        case 4: {
          const char* t = kTokens[pick(std::size(kTokens))];
          b.insert(b.begin() + long(pick(b.size() + 1)), t, t + std::strlen(t));
          break;
        }
        case 5: {  // ASCII digits become other digits: counts, offsets, indices in text formats
          for (int tries = 0; tries < 16 && !b.empty(); ++tries) {
            uint8_t& c = b[pick(b.size())];
            if (c >= '0' && c <= '9') {
              c = uint8_t('0' + pick(10));
              break;
            }
          }
          break;
        }
        case 6:  // duplicate a chunk
          if (!b.empty() && b.size() < (4u << 20)) {
            const size_t from = pick(b.size()), len = 1 + pick(std::min<size_t>(256, b.size() - from));
            std::vector<uint8_t> chunk(b.begin() + long(from), b.begin() + long(from + len));
            b.insert(b.begin() + long(pick(b.size() + 1)), chunk.begin(), chunk.end());
          }
          break;
        case 7: {  // splice: the head of this seed, the tail of another
          const auto& other = seeds[pick(seeds.size())];
          const size_t cut = pick(b.size() + 1), from = pick(other.size() + 1);
          b.resize(cut);
          b.insert(b.end(), other.begin() + long(from), other.end());
          break;
        }
      }
    }
    current = b;
    LLVMFuzzerTestOneInput(current.data(), current.size());
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("%s: %zu seeds and %ld mutated inputs in %.1f s: no crash, every property held\n", argv[0],
              seeds.size(), iterations, s);
  return 0;
}
