// Subcommands of embody-avatar, the command-line tool for avatar authors.
#pragma once

#include <string>
#include <vector>

namespace embody::tool {

using Args = std::vector<std::string>;

// Each returns the process exit status: 0 when every file was read, 1 when any could not be,
// 2 for a usage error.
int inspect_command(const Args& args);
int classify_command(const Args& args);
int ik_eval_command(const Args& args);
int ik_table_command(const Args& args);

}  // namespace embody::tool
