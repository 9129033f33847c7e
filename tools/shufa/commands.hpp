// Subcommands of the shufa CLI. Each returns the process exit code; argv[0] is the
// subcommand's own name. Errors: one line on stderr, non-zero exit.
#pragma once

#include <string>
#include <vector>

namespace shufa::cli {

int runDecompose(int argc, char** argv);  ///< shufa decompose IMAGE --out DIR [--method paper]
int runCorpus(int argc, char** argv);     ///< shufa corpus --out DIR [--top N]
int runBench(int argc, char** argv);  ///< shufa bench decompose [--top N] [--input outline|font]
int runTrain(int argc, char** argv);  ///< shufa train order|classifier --out FILE [--top N]
int runTrainClassifier(const std::vector<std::string>& words);  ///< words[0] == "classifier"
int runTrainBridges(const std::vector<std::string>& words);     ///< words[0] == "bridges"
int runClassify(int argc, char** argv);
int runBenchClassify(int argc, char** argv);  ///< argv[0] == "classify"
int runBenchPipeline(int argc, char** argv);  ///< argv[0] == "pipeline"
int runStyle(int argc, char** argv);          ///< shufa style build|show
int runGesture(int argc, char** argv);  ///< shufa gesture import FILE --style NAME --type TYPE
int runWrite(int argc, char** argv);    ///< shufa write IMAGE [--dispatch URL | --gcode FILE]
int runRender(int argc, char** argv);   ///< shufa render (IMAGE | JOB.gcode) --out DIR
int runArm(int argc,
           char** argv);  ///< shufa arm status|set-pose|home|unlock|jog|configure|park URL
int runModel(int argc, char** argv);  ///< shufa model convert order|classifier IN --out OUT

}  // namespace shufa::cli
