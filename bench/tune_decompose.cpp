// Grid search of decomposition parameters on the corpus (tuning set only: Jun Da ranks
// 1-3,500, outlines of the gkai00mp-derived data). Prints F1 / mean IoU / exact per setting.
// usage: shufa-tune-decompose [--top N] [--threads N] name=v1,v2,... [name=...]
#include <iostream>
#include <map>
#include <sstream>
#include <string>

#include "corpus/corpus.hpp"
#include "eval/decompose_bench.hpp"

namespace {

using shufa::decompose::DecomposeParams;

void setParam(DecomposeParams& p, const std::string& name, double v) {
  static const std::map<std::string, void (*)(DecomposeParams&, double)> kSetters = {
      {"margin_px", [](DecomposeParams& p, double v) { p.margin_px = int(v); }},
      {"min_component_area_px",
       [](DecomposeParams& p, double v) { p.min_component_area_px = int(v); }},
      {"harris_block_size", [](DecomposeParams& p, double v) { p.harris_block_size = int(v); }},
      {"harris_k", [](DecomposeParams& p, double v) { p.harris_k = v; }},
      {"harris_quality", [](DecomposeParams& p, double v) { p.harris_quality = v; }},
      {"harris_min_separation",
       [](DecomposeParams& p, double v) { p.harris_min_separation = int(v); }},
      {"tangent_iota_px", [](DecomposeParams& p, double v) { p.tangent_iota_px = int(v); }},
      {"tangent_delta_px", [](DecomposeParams& p, double v) { p.tangent_delta_px = v; }},
      {"adjacent_radius_px", [](DecomposeParams& p, double v) { p.adjacent_radius_px = v; }},
      {"slope_neighbour_px", [](DecomposeParams& p, double v) { p.slope_neighbour_px = int(v); }},
      {"min_stroke_area_px", [](DecomposeParams& p, double v) { p.min_stroke_area_px = int(v); }},
      {"method",
       [](DecomposeParams& p, double v) {
         p.method = v > 0 ? shufa::decompose::Method::kBridges : shufa::decompose::Method::kPaper;
       }},
      {"corner_baseline_px", [](DecomposeParams& p, double v) { p.corner_baseline_px = int(v); }},
      {"corner_min_turn_rad", [](DecomposeParams& p, double v) { p.corner_min_turn_rad = v; }},
      {"direction_baseline_px",
       [](DecomposeParams& p, double v) { p.direction_baseline_px = int(v); }},
      {"bridge_max_distance_px",
       [](DecomposeParams& p, double v) { p.bridge_max_distance_px = v; }},
      {"bridge_distance_scale_px",
       [](DecomposeParams& p, double v) { p.bridge_distance_scale_px = v; }},
      {"bridge_min_ink", [](DecomposeParams& p, double v) { p.bridge_min_ink = v; }},
      {"bridge_reversal_penalty",
       [](DecomposeParams& p, double v) { p.bridge_reversal_penalty = v; }},
      {"bridge_min_score", [](DecomposeParams& p, double v) { p.bridge_min_score = v; }},
      {"bridge_weak_turn_rad", [](DecomposeParams& p, double v) { p.bridge_weak_turn_rad = v; }},
      {"bridge_closing_cost", [](DecomposeParams& p, double v) { p.bridge_closing_cost = v; }},
      {"bridge_closing_tolerance_rad",
       [](DecomposeParams& p, double v) { p.bridge_closing_tolerance_rad = v; }},
      {"bridge_weak_corner_penalty",
       [](DecomposeParams& p, double v) { p.bridge_weak_corner_penalty = v; }},
      {"bridge_min_probability",
       [](DecomposeParams& p, double v) { p.bridge_min_probability = v; }},
      {"branch_spur_widths", [](DecomposeParams& p, double v) { p.branch_spur_widths = v; }},
      {"branch_merge_widths", [](DecomposeParams& p, double v) { p.branch_merge_widths = v; }},
      {"branch_reach_widths", [](DecomposeParams& p, double v) { p.branch_reach_widths = v; }},
      {"branch_max_bend_rad", [](DecomposeParams& p, double v) { p.branch_max_bend_rad = v; }},
      {"join_axis_tolerance_rad",
       [](DecomposeParams& p, double v) { p.join_axis_tolerance_rad = v; }},
      {"join_max_cut_px", [](DecomposeParams& p, double v) { p.join_max_cut_px = v; }},
      {"crossing_blob_max_area_widths2",
       [](DecomposeParams& p, double v) { p.crossing_blob_max_area_widths2 = v; }},
      {"crossing_blob_max_span_widths",
       [](DecomposeParams& p, double v) { p.crossing_blob_max_span_widths = v; }},
      {"tip_max_area_widths2", [](DecomposeParams& p, double v) { p.tip_max_area_widths2 = v; }},
      {"tip_max_span_widths", [](DecomposeParams& p, double v) { p.tip_max_span_widths = v; }},
      {"rejoin_crossed", [](DecomposeParams& p, double v) { p.rejoin_crossed = v != 0; }},
      {"rejoin_max_gap_widths", [](DecomposeParams& p, double v) { p.rejoin_max_gap_widths = v; }},
      {"rejoin_contact_max_turn_rad",
       [](DecomposeParams& p, double v) { p.rejoin_contact_max_turn_rad = v; }},
      {"rejoin_end_max_turn_rad",
       [](DecomposeParams& p, double v) { p.rejoin_end_max_turn_rad = v; }},
      {"rejoin_min_crossed", [](DecomposeParams& p, double v) { p.rejoin_min_crossed = v; }},
      {"rejoin_reach_widths", [](DecomposeParams& p, double v) { p.rejoin_reach_widths = v; }},
  };
  const auto it = kSetters.find(name);
  if (it == kSetters.end()) throw std::invalid_argument("unknown parameter " + name);
  it->second(p, v);
}

}  // namespace

int main(int argc, char** argv) {
  try {
    int top = 3500, threads = 2;
    std::vector<std::pair<std::string, std::vector<double>>> grid;
    for (int i = 1; i < argc; ++i) {
      const std::string arg = argv[i];
      if (arg == "--top" && i + 1 < argc) {
        top = std::stoi(argv[++i]);
      } else if (arg == "--threads" && i + 1 < argc) {
        threads = std::stoi(argv[++i]);
      } else if (const auto eq = arg.find('='); eq != std::string::npos) {
        std::vector<double> values;
        std::stringstream list(arg.substr(eq + 1));
        for (std::string v; std::getline(list, v, ',');) values.push_back(std::stod(v));
        grid.emplace_back(arg.substr(0, eq), values);
      } else {
        throw std::invalid_argument("unexpected argument " + arg);
      }
    }
    if (top > 3500) throw std::invalid_argument("tuning is restricted to Jun Da ranks 1-3500");
    shufa::corpus::Corpus corpus(shufa::corpus::defaultSources());
    const auto characters = corpus.topCharacters(top);
    std::map<std::string, shufa::corpus::GroundTruth> truth;
    for (const auto& c : characters) truth.emplace(c, corpus.render(c, 160));
    shufa::eval::DecomposeBenchStages stages;
    stages.render = [&](const std::string& c) { return truth.at(c); };
    stages.decompose = [](const cv::Mat& image, const DecomposeParams& params) {
      return shufa::decompose::decompose(image, params);
    };
    // Every combination of the grid, odometer style.
    std::vector<size_t> at(grid.size(), 0);
    while (true) {
      shufa::eval::DecomposeBenchOptions options;
      options.top_n = top;
      options.threads = threads;
      options.inputs = {"outline"};
      std::string label;
      for (size_t g = 0; g < grid.size(); ++g) {
        setParam(options.params, grid[g].first, grid[g].second[at[g]]);
        label += grid[g].first + "=" + std::to_string(grid[g].second[at[g]]) + " ";
      }
      const auto report = shufa::eval::runDecomposeBench(characters, stages, options);
      const auto& overall = report["inputs"]["outline"]["overall"];
      std::cout << label << "F1 " << overall["f1"] << " meanIoU " << overall["mean_iou"]
                << " exact " << overall["exact_rate"] << " count " << overall["count_exact_rate"]
                << std::endl;
      size_t g = 0;
      for (; g < grid.size(); ++g) {
        if (++at[g] < grid[g].second.size()) break;
        at[g] = 0;
      }
      if (g == grid.size()) break;
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "shufa-tune-decompose: " << e.what() << "\n";
    return 1;
  }
}
