// TEMPORARY placeholder while the command is being written; replaced before commit.
#include <iostream>
#include "commands.hpp"
namespace shufa::cli {
int runCorpus(int, char**) { std::cerr << "shufa corpus: not built yet\n"; return 1; }
}  // namespace shufa::cli
