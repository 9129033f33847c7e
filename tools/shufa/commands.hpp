// Subcommands of the shufa CLI. Each returns the process exit code; argv[0] is the
// subcommand's own name. Errors: one line on stderr, non-zero exit.
#pragma once

namespace shufa::cli {

int runDecompose(int argc, char** argv);  ///< shufa decompose IMAGE --out DIR [--method paper]
int runCorpus(int argc, char** argv);     ///< shufa corpus --out DIR [--top N]
int runBench(int argc, char** argv);  ///< shufa bench decompose [--top N] [--input outline|font]
int runTrain(int argc, char** argv);  ///< shufa train order --out FILE [--top N]

}  // namespace shufa::cli
