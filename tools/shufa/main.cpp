// shufa: calligraphy robot studio, command line.
#include <cstring>
#include <iostream>
#include <string>

#include "commands.hpp"

namespace {

void printUsage(std::ostream& out) {
  out << "usage: shufa <command> [options]\n"
         "commands:\n"
         "  decompose IMAGE --out DIR   split a character image into strokes (result.json, masks,\n"
         "                              overlay.png)\n"
         "  corpus --out DIR [--top N]  write the ground-truth corpus (images, masks, medians)\n"
         "  bench decompose [options]   measure decomposition against the corpus\n"
         "  train order --out FILE      learn the stroke-order model from the corpus\n"
         "  train classifier --out FILE learn the stroke classifier (libsvm) from the corpus\n"
         "  train bridges --out FILE    learn the bridge check (C++ source compiled into the "
         "engine)\n"
         "  classify IMAGE              name each stroke of a character image\n"
         "  style build|show            make the shipped styles, or list what a style holds\n"
         "  gesture import FILE         store a recorded gesture as a stroke of a style\n"
         "  write IMAGE                 plan the robot's writing; stream it or write G-code\n"
         "  render IMAGE|JOB --out DIR  preview the writing: frames of the arm and the ink\n"
         "  arm COMMAND URL             the arm's controller: status, set-pose, home, unlock, "
         "jog,\n"
         "                              configure, park\n"
         "  model convert KIND IN --out OUT  rewrite a model in its binary or text form\n"
         "run 'shufa <command> --help' for a command's options\n";
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
    printUsage(argc < 2 ? std::cerr : std::cout);
    return argc < 2 ? 2 : 0;
  }
  const std::string command = argv[1];
  try {
    if (command == "decompose") return shufa::cli::runDecompose(argc - 1, argv + 1);
    if (command == "corpus") return shufa::cli::runCorpus(argc - 1, argv + 1);
    if (command == "bench") return shufa::cli::runBench(argc - 1, argv + 1);
    if (command == "train") return shufa::cli::runTrain(argc - 1, argv + 1);
    if (command == "classify") return shufa::cli::runClassify(argc - 1, argv + 1);
    if (command == "style") return shufa::cli::runStyle(argc - 1, argv + 1);
    if (command == "gesture") return shufa::cli::runGesture(argc - 1, argv + 1);
    if (command == "write") return shufa::cli::runWrite(argc - 1, argv + 1);
    if (command == "arm") return shufa::cli::runArm(argc - 1, argv + 1);
    if (command == "render") return shufa::cli::runRender(argc - 1, argv + 1);
    if (command == "model") return shufa::cli::runModel(argc - 1, argv + 1);
  } catch (const std::exception& error) {
    std::cerr << "shufa " << command << ": " << error.what() << "\n";
    return 1;
  }
  std::cerr << "shufa: unknown command '" << command << "' (try 'shufa --help')\n";
  return 2;
}
