// embody-avatar: inspect, classify and evaluate avatars from the command line.
#include <cstdio>
#include <cstring>
#include <string>

#include "commands.hpp"

namespace {

void usage() {
  std::fputs(
      "usage: embody-avatar COMMAND [options] FILE...\n"
      "commands:\n"
      "  inspect [--json] FILE...   node tree with joint flags, rest world positions, height\n"
      "  classify [--strategy seed|full] [--json | --explain] FILE...\n"
      "                             humanoid slots, facing, up, pose, warnings (exit 1: a file failed);\n"
      "                             --explain: the cues that chose each slot and the facing votes\n"
      "  ik-eval --bvh FILE [--avatar FILE] [--solver full|baseline] [--json] [--dump FILE] [--units M]\n"
      "                             IK from head + wrists of a mocap clip vs the clip (MPJPE, jitter, ...)\n"
      "  ik-table --motions FILE_OR_DIR... --avatars FILE_OR_DIR... [--json]\n"
      "                             every clip on every avatar through calibration: hands, head, stretch, limits\n",
      stderr);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) {
    usage();
    return argc < 2 ? 2 : 0;
  }
  const std::string command = argv[1];
  embody::tool::Args args(argv + 2, argv + argc);
  if (command == "inspect") return embody::tool::inspect_command(args);
  if (command == "classify") return embody::tool::classify_command(args);
  if (command == "ik-eval") return embody::tool::ik_eval_command(args);
  if (command == "ik-table") return embody::tool::ik_table_command(args);
  std::fprintf(stderr, "embody-avatar: unknown command '%s'\n", command.c_str());
  usage();
  return 2;
}
