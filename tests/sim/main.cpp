// embody-sim: many simulated users in one process against an embody-server on this machine
// (a load run: load_run.hpp), or, with --chaos, actors that try to break it (chaos_run.hpp).
#include <cstdio>
#include <string>
#include <vector>

#include "chaos_run.hpp"
#include "load_run.hpp"

using namespace embody::sim;

int main(int argc, char** argv) {
  const std::vector<std::string> args(argv + 1, argv + argc);
  if (chaos::wants_chaos(args)) return chaos::chaos_main(args);  // issue 13's chaos mode
  auto parsed = parse_options(args);
  if (!parsed.options) {
    std::fputs(parsed.message.c_str(), parsed.exit_code ? stderr : stdout);
    return parsed.exit_code;
  }
  return run_load(*parsed.options);
}
