// TEMPORARY placeholder while the command is being written; replaced before commit.
#include <iostream>
#include "commands.hpp"
namespace shufa::cli {
int runBench(int, char**) { std::cerr << "shufa bench: not built yet\n"; return 1; }
}  // namespace shufa::cli
