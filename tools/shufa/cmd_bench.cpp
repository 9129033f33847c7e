// shufa bench decompose: decompose the corpus' characters and score them against the
// ground-truth strokes; a table on stdout, the full report as JSON on request.
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "args.hpp"
#include "commands.hpp"
#include "corpus/corpus.hpp"
#include "eval/decompose_bench.hpp"
#include "eval/degrade.hpp"
#include "order/order.hpp"

namespace shufa::cli {
namespace {

constexpr const char* kUsage =
    "usage: shufa bench decompose [--top N] [--input SETS] [--threads N]\n"
    "       (shufa bench classify --help, shufa bench pipeline --help: the classifier's\n"
    "       benchmark and the upload path's)\n"
    "                             [--json FILE|-] [--method bridges|paper|both]\n"
    "                             [--order model|reading] [--order-model FILE]\n"
    "                             [--page-px N] [--glyph-px N]\n"
    "  --top N        the N most frequent characters (default 3500)\n"
    "  --input SETS   comma list of: outline (rendered stroke outlines), font (Kai glyph),\n"
    "                 both (the two, default), page (on a 480 px page with margins), grid,\n"
    "                 texture, lighting, rotate, blur, noise, jpeg (each alone on the page),\n"
    "                 combined (all of them), degraded (page, each alone and combined)\n"
    "  --threads N    worker threads (default 1); timings are per decompose call\n"
    "  --json FILE    write the full report as JSON; '-' prints it after the table\n"
    "  --method NAME  bridges (default), paper, or both side by side\n"
    "  --order BY     stroke order by the model (default; each character is ordered by the\n"
    "                 fold model that never saw it) or by the reading rule\n"
    "  --order-model FILE  the order model (default: the shipped one)\n"
    "  --page-px N    size of the degraded pages (default 480) ...\n"
    "  --glyph-px N   ... and of the character on them (default 300)\n";

struct BenchArgs {
  eval::DecomposeBenchOptions options;
  std::optional<std::string> json_path;
  std::string order_by = "model";
  std::filesystem::path order_model = order::defaultModelPath();
  bool help = false;
};

/// Usage mistakes: reported as one line, exit 2.
struct UsageError {
  std::string message;
};

int parsePositive(const std::string& option, const std::string& text) {
  const std::optional<int> value = parsePositiveInt(text);
  if (!value || *value > 1'000'000) {
    throw UsageError{option + " needs a positive whole number, got '" + text + "'"};
  }
  return *value;
}

/// "both" = outline and font; "degraded" = every degraded page set; or a comma list.
std::vector<std::string> inputSets(const std::string& value) {
  std::vector<std::string> sets;
  size_t start = 0;
  while (start <= value.size()) {
    const size_t comma = std::min(value.find(',', start), value.size());
    const std::string name = value.substr(start, comma - start);
    if (name == "both") {
      sets.insert(sets.end(), {"outline", "font"});
    } else if (name == "degraded") {
      const auto& degraded = eval::degradedInputSets();
      sets.insert(sets.end(), degraded.begin(), degraded.end());
    } else if (!name.empty()) {
      sets.push_back(name);
    }
    start = comma + 1;
  }
  if (sets.empty()) throw UsageError{"--input needs at least one input set"};
  return sets;
}

BenchArgs parseArgs(int argc, char** argv) {
  BenchArgs args;
  std::vector<std::string> words(argv + 1, argv + argc);
  if (!words.empty() && (words[0] == "--help" || words[0] == "-h")) {
    args.help = true;
    return args;
  }
  if (words.empty()) throw UsageError{"missing benchmark name (try 'shufa bench --help')"};
  if (words[0] != "decompose") {
    throw UsageError{"unknown benchmark '" + words[0] + "' (decompose, classify or pipeline)"};
  }
  for (size_t i = 1; i < words.size(); ++i) {
    const std::string& option = words[i];
    if (option == "--help" || option == "-h") {
      args.help = true;
      return args;
    }
    if (option != "--top" && option != "--input" && option != "--threads" && option != "--json" &&
        option != "--method" && option != "--order" && option != "--order-model" &&
        option != "--page-px" && option != "--glyph-px") {
      throw UsageError{"unknown option '" + option + "' (try 'shufa bench --help')"};
    }
    if (i + 1 >= words.size()) throw UsageError{option + " needs a value"};
    const std::string& value = words[++i];
    if (option == "--top") {
      args.options.top_n = parsePositive(option, value);
    } else if (option == "--page-px") {
      args.options.page_size_px = parsePositive(option, value);
    } else if (option == "--glyph-px") {
      args.options.page_glyph_px = parsePositive(option, value);
    } else if (option == "--threads") {
      args.options.threads = parsePositive(option, value);
    } else if (option == "--input") {
      args.options.inputs = inputSets(value);
    } else if (option == "--order") {
      if (value != "model" && value != "reading") {
        throw UsageError{"--order must be model or reading, got '" + value + "'"};
      }
      args.order_by = value;
    } else if (option == "--order-model") {
      args.order_model = value;
    } else if (option == "--json") {
      if (value.empty()) throw UsageError{"--json needs a file name or '-'"};
      args.json_path = value;
    } else {  // --method
      if (value != "paper" && value != "bridges" && value != "both") {
        throw UsageError{"unknown method '" + value + "' (bridges, paper or both)"};
      }
      args.options.method = value;
    }
  }
  return args;
}

void printRow(const std::string& group, const nlohmann::json& a) {
  std::printf(
      "  %-10s %6ld  %6.3f %6.3f %6.3f  %7.3f  %6.3f %9.3f  %6.3f %6.3f  %7.2f %7.2f  %8.1f\n",
      group.c_str(), a.at("characters").get<long>(), a.at("precision").get<double>(),
      a.at("recall").get<double>(), a.at("f1").get<double>(), a.at("mean_iou").get<double>(),
      a.at("exact_rate").get<double>(), a.at("count_exact_rate").get<double>(),
      a.at("order_exact_rate").get<double>(), a.at("mean_kendall_tau").get<double>(),
      a.at("median_ms").get<double>(), a.at("p99_ms").get<double>(),
      a.at("characters_per_second").get<double>());
}

void printTable(const nlohmann::json& report) {
  std::printf(
      "decompose benchmark: method %s, %ld characters (%ld scored), %d thread(s), "
      "match at IoU >= %.2f, %.1f s wall\n",
      report.at("method").get<std::string>().c_str(), report.at("characters").get<long>(),
      report.at("characters_scored").get<long>(), report.at("threads").get<int>(),
      report.at("min_iou").get<double>(), report.at("wall_seconds").get<double>());
  const nlohmann::json& domain = report.at("domain");
  std::printf("paper domain (%s): %ld in, %ld outside\n",
              domain.at("rule").get<std::string>().c_str(), domain.at("in_domain").get<long>(),
              domain.at("outside").get<long>());
  if (!report.at("skipped").empty()) {
    std::printf("skipped (no ground truth): %zu\n", report.at("skipped").size());
  }
  for (const auto& name : report.at("input_sets")) {
    const nlohmann::json& input = report.at("inputs").at(name.get<std::string>());
    std::printf("\ninput %s: %ld decompose failures, %ld errors", name.get<std::string>().c_str(),
                input.at("failures").get<long>(), input.at("errors").get<long>());
    if (input.at("no_input").get<long>() > 0) {
      std::printf(", %ld without this input", input.at("no_input").get<long>());
    }
    std::printf("\n  %-10s %6s  %6s %6s %6s  %7s  %6s %9s  %6s %6s  %7s %7s  %8s\n", "group",
                "chars", "P", "R", "F1", "meanIoU", "exact", "cnt-exact", "order", "tau", "med-ms",
                "p99-ms", "chars/s");
    printRow("overall", input.at("overall"));
    for (const char* bucket : {"1-4", "5-8", "9-12", "13+"}) {
      printRow(std::string(bucket) + " str", input.at("by_stroke_count").at(bucket));
    }
    printRow("in_domain", input.at("by_domain").at("in_domain"));
    printRow("outside", input.at("by_domain").at("outside"));
    if (!input.at("worst").empty()) {
      std::string worst;
      for (const auto& entry : input.at("worst")) {
        worst += " " + entry.at("character").get<std::string>();
      }
      std::printf("  worst:%s\n", worst.c_str());
    }
  }
}

}  // namespace

int runBench(int argc, char** argv) {
  if (argc > 1 && std::string(argv[1]) == "classify") return runBenchClassify(argc - 1, argv + 1);
  if (argc > 1 && std::string(argv[1]) == "pipeline") return runBenchPipeline(argc - 1, argv + 1);
  BenchArgs args;
  try {
    args = parseArgs(argc, argv);
  } catch (const UsageError& error) {
    std::cerr << "shufa bench: " << error.message << "\n";
    return 2;
  }
  if (args.help) {
    std::cout << kUsage;
    return 0;
  }

  // Progress only on a terminal, so redirected stderr stays a clean error channel.
  if (isatty(STDERR_FILENO)) {
    args.options.progress = [](int done, int total) {
      if (done % 50 == 0 || done == total) {
        std::fprintf(stderr, "\r%d/%d characters%s", done, total, done == total ? "\n" : "");
      }
    };
  }
  const corpus::Corpus corpus(corpus::defaultSources());
  std::optional<order::StrokeOrderModel> order_model;
  if (args.order_by == "model") {
    order_model = order::StrokeOrderModel::load(args.order_model);
    args.options.order_model = &*order_model;
  }
  // "both" measures the two methods side by side in one run, on the same characters.
  std::vector<std::string> methods{args.options.method};
  if (args.options.method == "both") methods = {"bridges", "paper"};
  nlohmann::json report;
  for (const std::string& method : methods) {
    eval::DecomposeBenchOptions options = args.options;
    options.method = method;
    options.params.method = decompose::parseMethod(method);
    nlohmann::json one = eval::runDecomposeBench(corpus, options);
    if (methods.size() > 1) std::printf(method == methods.front() ? "" : "\n");
    printTable(one);
    if (methods.size() == 1) {
      report = std::move(one);
    } else {
      report["methods"][method] = std::move(one);
    }
  }

  // Replace rather than throw on invalid UTF-8 in error messages from third-party code.
  const std::string json = report.dump(2, ' ', false, nlohmann::json::error_handler_t::replace);
  if (args.json_path == "-") {
    std::printf("%s\n", json.c_str());
  } else if (args.json_path) {
    std::ofstream out(*args.json_path, std::ios::binary);
    out << json << "\n";
    out.close();
    if (!out) {
      std::cerr << "shufa bench: cannot write '" << *args.json_path << "'\n";
      return 1;
    }
  }
  return 0;
}

}  // namespace shufa::cli
