// shufa bench pipeline: the server's upload path, stage by stage, on corpus characters:
// decode the PNG, decompose, order, classify, encode the files, store them (a real SQLite
// data directory). Medians and p99 per character, in milliseconds.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "codec/codec.hpp"
#include "commands.hpp"
#include "corpus/corpus.hpp"
#include "eval/degrade.hpp"
#include "pipeline/read_page.hpp"
#include "storage/store.hpp"

namespace shufa::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr const char* kUsage =
    "usage: shufa bench pipeline [--top N] [--input outline|font|page] [--threads T]\n"
    "                            [--json FILE|-]\n"
    "  Runs each of the N most frequent characters (default 500, at most 3500) through the\n"
    "  server's upload path: its PNG decoded, decomposed, ordered (the shipped model),\n"
    "  classified (the build's classifier), the masks and overlay encoded, all stored in a\n"
    "  fresh data directory (SQLite and files, as the server does). Prints the median and\n"
    "  p99 milliseconds of each stage per character; --json writes them (decode_ms,\n"
    "  decompose_ms, order_ms, classify_ms, encode_ms, store_ms, total_ms, each also as\n"
    "  NAME_p99, and strokes_per_char) and the first load of each model (load_order_ms,\n"
    "  load_classifier_ms, with the files' names). T workers take characters in turn\n"
    "  (default 1).\n"
    "  --input: the outline rendering at 160 px (default), the Kai glyph, or the outline\n"
    "  at 300 px on a 480 px page.\n";

struct Args {
  int top = 500, threads = 1;
  std::string input = "outline", json_path;
};

Args parse(int argc, char** argv) {
  Args args;
  for (int i = 1; i < argc; ++i) {
    const std::string option = argv[i];
    if (i + 1 >= argc) throw std::invalid_argument("option '" + option + "' needs a value");
    const std::string value = argv[++i];
    if (option == "--top") {
      args.top = std::stoi(value);
    } else if (option == "--threads") {
      args.threads = std::stoi(value);
    } else if (option == "--input") {
      args.input = value;
    } else if (option == "--json") {
      args.json_path = value;
    } else {
      throw std::invalid_argument("unknown option '" + option + "'");
    }
  }
  if (args.top < 1 || args.top > 3500) throw std::invalid_argument("--top is 1 to 3500");
  if (args.threads < 1 || args.threads > 64) throw std::invalid_argument("--threads is 1 to 64");
  if (args.input != "outline" && args.input != "font" && args.input != "page")
    throw std::invalid_argument("--input is outline, font or page, not '" + args.input + "'");
  return args;
}

/// One character's upload bytes, as a client would send them (PNG).
std::vector<unsigned char> uploadBytes(const corpus::Corpus& corpus, const std::string& input,
                                       const std::string& character, int rank) {
  cv::Mat image;
  if (input == "page") {
    image = eval::degradePage(corpus.render(character, 300), {}, static_cast<std::uint64_t>(rank))
                .image;
  } else {
    const corpus::GroundTruth truth = corpus.render(character, 160);
    image = input == "font" ? truth.font_image : truth.outline_image;
  }
  if (image.empty()) return {};
  return codec::encodePng(image);
}

struct Sample {
  pipeline::StageTimes times;
  double store_ms = 0, total_ms = 0;
  size_t strokes = 0;
};

double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

double quantile(std::vector<double> values, double q) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  const size_t at = static_cast<size_t>(q * static_cast<double>(values.size() - 1) + 0.5);
  return values[std::min(at, values.size() - 1)];
}

nlohmann::json report(const std::vector<Sample>& samples, const Args& args, size_t failures,
                      double wall_s) {
  nlohmann::json out = {{"benchmark", "pipeline"}, {"characters", samples.size()},
                        {"failures", failures},    {"input", args.input},
                        {"threads", args.threads}, {"top_n", args.top},
                        {"wall_seconds", wall_s}};
  const auto stage = [&](const char* name, auto value_of) {
    std::vector<double> values;
    for (const Sample& s : samples) values.push_back(value_of(s));
    out[name] = quantile(values, 0.5);
    out[std::string(name) + "_p99"] = quantile(values, 0.99);
  };
  stage("decode_ms", [](const Sample& s) { return s.times.decode_ms; });
  stage("decompose_ms", [](const Sample& s) { return s.times.decompose_ms; });
  stage("order_ms", [](const Sample& s) { return s.times.order_ms; });
  stage("classify_ms", [](const Sample& s) { return s.times.classify_ms; });
  stage("encode_ms", [](const Sample& s) { return s.times.encode_ms; });
  stage("store_ms", [](const Sample& s) { return s.store_ms; });
  stage("total_ms", [](const Sample& s) { return s.total_ms; });
  double strokes = 0;
  for (const Sample& s : samples) strokes += static_cast<double>(s.strokes);
  out["strokes_per_char"] = samples.empty() ? 0 : strokes / static_cast<double>(samples.size());
  return out;
}

}  // namespace

int runBenchPipeline(int argc, char** argv) {
  if (argc > 1 && (std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h")) {
    std::cout << kUsage;
    return 0;
  }
  Args args;
  try {
    args = parse(argc, argv);
  } catch (const std::exception& error) {
    std::cerr << "shufa bench pipeline: " << error.what() << "\n";
    return 2;
  }
  const corpus::Corpus corpus(corpus::defaultSources());
  const auto characters = corpus.topCharacters(args.top);
  std::vector<std::vector<unsigned char>> uploads;
  for (size_t i = 0; i < characters.size(); ++i)
    uploads.push_back(uploadBytes(corpus, args.input, characters[i], static_cast<int>(i) + 1));
  // Each model's first load in this process, as a program starting up pays it.
  auto load_start = Clock::now();
  const auto order_model = order::StrokeOrderModel::load(order::defaultModelPath());
  const double load_order_ms = msSince(load_start);
  load_start = Clock::now();
  const auto classifier = learn::StrokeClassifier::load(learn::defaultClassifierPath());
  const double load_classifier_ms = msSince(load_start);
  const fs::path data_dir =
      fs::temp_directory_path() / ("shufa-bench-pipeline-" + std::to_string(::getpid()));
  fs::remove_all(data_dir);
  std::optional<server::Store> store;
  store.emplace(data_dir);

  std::vector<std::optional<Sample>> samples(uploads.size());
  std::atomic<size_t> next = 0;
  const auto work = [&] {
    for (size_t i; (i = next++) < uploads.size();) {
      if (uploads[i].empty()) continue;
      Sample sample;
      const auto start = Clock::now();
      try {
        decompose::DecomposeParams params;
        auto stage = Clock::now();
        const cv::Mat image = decompose::decodeImage(uploads[i], params);
        sample.times.decode_ms = msSince(stage);
        const pipeline::PageReading reading =
            pipeline::readPage(image, params, {&order_model, &classifier}, &sample.times);
        const pipeline::EncodedReading encoded =
            pipeline::encodeReading(image, reading, params, "default", &sample.times);
        stage = Clock::now();
        store->addCharacter(uploads[i], ".png", encoded.document.dump(), encoded.files);
        sample.store_ms = msSince(stage);
        for (const auto& character : reading.page.characters)
          sample.strokes += character.strokes.size();
      } catch (const decompose::DecomposeError&) {
        continue;  // counted as a failure below
      }
      sample.total_ms = msSince(start);
      samples[i] = sample;
    }
  };
  const auto wall_start = Clock::now();
  std::vector<std::thread> workers;
  for (int t = 0; t < args.threads; ++t) workers.emplace_back(work);
  for (auto& worker : workers) worker.join();
  const double wall_s = msSince(wall_start) / 1000;
  store.reset();
  fs::remove_all(data_dir);

  std::vector<Sample> done;
  for (const auto& sample : samples)
    if (sample) done.push_back(*sample);
  nlohmann::json out = report(done, args, uploads.size() - done.size(), wall_s);
  out["load_order_ms"] = load_order_ms;
  out["load_classifier_ms"] = load_classifier_ms;
  out["order_model"] = order::defaultModelPath().filename().string();
  out["classifier"] = fs::path(learn::defaultClassifierPath()).filename().string();
  std::printf(
      "pipeline benchmark: %zu characters (%s), %d thread(s), %.1f s wall, %.1f strokes "
      "per character, %zu failures\n",
      done.size(), args.input.c_str(), args.threads, wall_s, out["strokes_per_char"].get<double>(),
      out["failures"].get<size_t>());
  std::printf("  %-10s %9s %9s\n", "stage", "median-ms", "p99-ms");
  for (const char* name :
       {"decode", "decompose", "order", "classify", "encode", "store", "total"}) {
    const std::string key = std::string(name) + "_ms";
    std::printf("  %-10s %9.3f %9.3f\n", name, out[key].get<double>(),
                out[key + "_p99"].get<double>());
  }
  std::printf("  models loaded in %.1f ms (order, %s) and %.1f ms (classifier, %s)\n",
              load_order_ms, out["order_model"].get<std::string>().c_str(), load_classifier_ms,
              out["classifier"].get<std::string>().c_str());
  if (args.json_path == "-") {
    std::cout << out.dump(2) << "\n";
  } else if (!args.json_path.empty()) {
    std::ofstream(args.json_path) << out.dump(2) << "\n";
  }
  return 0;
}

}  // namespace shufa::cli
