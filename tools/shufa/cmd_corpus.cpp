// shufa corpus: writes the rendered ground truth of the most frequent characters to disk.
#include <atomic>
#include <cmath>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "args.hpp"
#include "codec/codec.hpp"
#include "commands.hpp"
#include "corpus/corpus.hpp"

namespace shufa::cli {
namespace {

namespace fs = std::filesystem;
using corpus::Corpus;
using corpus::GroundTruth;

constexpr int kDefaultTop = 3500;
constexpr int kDefaultSizePx = 160;
constexpr int kMaxSizePx = 4096;

void printCorpusUsage(std::ostream& out) {
  out << "usage: shufa corpus --out DIR [--top N] [--size PX] [--jobs N]\n"
         "  --out DIR   output folder (created if missing)\n"
         "  --top N     the N most frequent characters with stroke data (default "
      << kDefaultTop
      << ")\n"
         "  --size PX   image size in pixels (default "
      << kDefaultSizePx
      << ")\n"
         "  --jobs N    worker threads (default: all cores)\n"
         "writes DIR/index.json and per character DIR/NNNN/ (NNNN = Jun Da rank): input.png\n"
         "(outline union), font.png (Kai glyph), stroke_00.png... (masks) and truth.json\n"
         "(types and medians in pixels, in writing order).\n"
         "sources: SHUFA_NODE_MODULES, SHUFA_TYPES_TSV, SHUFA_KAI_FONT override the defaults\n";
}

struct CorpusOptions {
  fs::path out_dir;
  int top = kDefaultTop;
  int size_px = kDefaultSizePx;
  int jobs = 0;  // 0: one per core.
  bool help = false;
};

// Returns an error message, or nothing when the arguments are usable.
std::optional<std::string> parseOptions(int argc, char** argv, CorpusOptions& options) {
  for (int i = 1; i < argc; ++i) {
    const std::string argument = argv[i];
    if (argument == "--help" || argument == "-h") {
      options.help = true;
      return std::nullopt;
    }
    const bool takes_value =
        argument == "--out" || argument == "--top" || argument == "--size" || argument == "--jobs";
    if (!takes_value) return "unknown argument '" + argument + "' (try --help)";
    if (i + 1 >= argc) return argument + " needs a value";
    const char* value = argv[++i];
    if (argument == "--out") {
      if (*value == '\0') return "--out needs a folder";
      options.out_dir = value;
      continue;
    }
    const std::optional<int> number = parsePositiveInt(value);
    if (!number) return argument + " needs a positive integer, got '" + value + "'";
    if (argument == "--top") options.top = *number;
    if (argument == "--size") {
      if (*number > kMaxSizePx) return "--size must be at most " + std::to_string(kMaxSizePx);
      options.size_px = *number;
    }
    if (argument == "--jobs") options.jobs = *number;
  }
  if (options.out_dir.empty()) return "--out DIR is required (try --help)";
  return std::nullopt;
}

std::string folderName(int rank) {
  std::ostringstream name;
  name << std::setw(4) << std::setfill('0') << rank;
  return name.str();
}

std::string maskFileName(std::size_t stroke) {
  std::ostringstream name;
  name << "stroke_" << std::setw(2) << std::setfill('0') << stroke << ".png";
  return name.str();
}

// Hundredths of a pixel are far below the data's own precision and keep truth.json small.
double roundedPx(double value) { return std::round(value * 100.0) / 100.0; }

// indent -1 writes one line: truth.json is mostly median coordinates, unreadable either way.
void writeJson(const fs::path& path, const nlohmann::json& value, int indent) {
  std::ofstream out(path);
  out << value.dump(indent) << "\n";
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

// Writes one character's folder; returns its index.json entry.
nlohmann::json writeCharacter(const GroundTruth& truth, int size_px, const fs::path& folder,
                              const std::string& folder_name) {
  fs::create_directories(folder);
  codec::writePng(folder / "input.png", truth.outline_image);
  nlohmann::json masks = nlohmann::json::array();
  for (std::size_t stroke = 0; stroke < truth.stroke_masks.size(); ++stroke) {
    codec::writePng(folder / maskFileName(stroke), truth.stroke_masks[stroke]);
    masks.push_back(maskFileName(stroke));
  }
  nlohmann::json font = nullptr;
  if (!truth.font_image.empty()) {
    codec::writePng(folder / "font.png", truth.font_image);
    font = "font.png";
  }
  nlohmann::json medians = nlohmann::json::array();
  for (const auto& median : truth.medians) {
    nlohmann::json points = nlohmann::json::array();
    for (const cv::Point2d& point : median) {
      points.push_back({roundedPx(point.x), roundedPx(point.y)});
    }
    medians.push_back(std::move(points));
  }
  const nlohmann::json types = truth.type_names;
  writeJson(folder / "truth.json",
            {{"character", truth.character},
             {"rank", truth.rank},
             {"size_px", size_px},
             {"strokes", truth.stroke_masks.size()},
             {"input", "input.png"},
             {"font", font},
             {"masks", masks},
             {"types", types},
             {"medians", medians}},
            -1);
  return {{"rank", truth.rank},
          {"character", truth.character},
          {"strokes", truth.stroke_masks.size()},
          {"types", types},
          {"dir", folder_name}};
}

}  // namespace

int runCorpus(int argc, char** argv) {
  CorpusOptions options;
  if (const auto error = parseOptions(argc, argv, options)) {
    std::cerr << "shufa corpus: " << *error << "\n";
    return 2;
  }
  if (options.help) {
    printCorpusUsage(std::cout);
    return 0;
  }

  const Corpus corpus(corpus::defaultSources());
  const std::vector<std::string> characters = corpus.topCharacters(options.top);
  fs::create_directories(options.out_dir);

  std::vector<nlohmann::json> entries(characters.size());
  std::atomic<std::size_t> next_character{0};
  std::atomic<bool> failed{false};
  std::mutex error_mutex;
  std::string first_error;
  auto work = [&] {
    while (!failed) {
      const std::size_t index = next_character++;
      if (index >= characters.size()) return;
      try {
        const GroundTruth truth = corpus.render(characters[index], options.size_px);
        // Unranked characters cannot come out of topCharacters, but keep folders unique.
        const int folder_rank = truth.rank > 0 ? truth.rank : static_cast<int>(index) + 1;
        const std::string folder_name = folderName(folder_rank);
        entries[index] =
            writeCharacter(truth, options.size_px, options.out_dir / folder_name, folder_name);
      } catch (const std::exception& error) {
        std::lock_guard lock(error_mutex);
        if (!failed.exchange(true)) first_error = characters[index] + ": " + error.what();
      }
    }
  };
  const unsigned hardware_threads = std::max(1u, std::thread::hardware_concurrency());
  const std::size_t thread_count =
      std::min<std::size_t>(options.jobs > 0 ? options.jobs : hardware_threads,
                            std::max<std::size_t>(1, characters.size()));
  std::vector<std::thread> workers;
  for (std::size_t i = 0; i < thread_count; ++i) workers.emplace_back(work);
  for (std::thread& worker : workers) worker.join();
  if (failed) {
    std::cerr << "shufa corpus: " << first_error << "\n";
    return 1;
  }

  writeJson(options.out_dir / "index.json", entries, 1);
  std::cout << "wrote " << characters.size() << " characters at " << options.size_px << " px to "
            << options.out_dir.string() << "\n";
  return 0;
}

}  // namespace shufa::cli
