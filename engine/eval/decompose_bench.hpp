// Decomposition benchmark: decompose the corpus' rendered characters and score the strokes
// against the ground-truth stroke masks (eval.hpp), overall and by group.
#pragma once

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include <functional>
#include <string>
#include <vector>

#include "corpus/corpus.hpp"
#include "decompose/decompose.hpp"
#include "order/order.hpp"

namespace shufa::eval {

/// What to benchmark and how.
struct DecomposeBenchOptions {
  int top_n = 3500;  ///< Most frequent characters (corpus.topCharacters).
  /// Input sets: "outline" (rendered stroke outlines), "font" (gkai00mp glyph), and the
  /// degraded pages of eval::degradedInputSets() ("page", "blur", ..., "combined").
  std::vector<std::string> inputs = {"outline", "font"};
  int page_size_px = 480;   ///< Degraded pages are this size ...
  int page_glyph_px = 300;  ///< ... with the character rendered this large on them.
  decompose::DecomposeParams params;
  int threads = 1;                 ///< Characters are split over this many std::threads.
  std::string method = "bridges";  ///< Must name params.method ("bridges" or "paper").
  double min_iou = 0.5;            ///< A predicted/truth pair matches at IoU >= this.
  int render_size_px = 160;        ///< Ground truth is rendered size x size.
  int worst_count = 20;            ///< Length of each input set's "worst" list.
  /// Orders the strokes of every decomposition (timed with it), using the fold model that
  /// never saw the character; null orders by order::readingOrder.
  const order::StrokeOrderModel* order_model = nullptr;
  /// Optional progress report (characters done, total); calls are serialized but may come
  /// from worker threads.
  std::function<void(int done, int total)> progress;
};

/// The stages the benchmark drives; the corpus overload uses Corpus::render and
/// decompose::decompose, tests substitute fakes. Both must be thread-safe when threads > 1.
struct DecomposeBenchStages {
  std::function<corpus::GroundTruth(const std::string& character)> render;
  /// Renders at options.page_glyph_px for degraded pages; needed only for those sets.
  std::function<corpus::GroundTruth(const std::string& character)> render_page;
  std::function<decompose::DecompositionResult(const cv::Mat& image,
                                               const decompose::DecomposeParams& params)>
      decompose;
};

/// Runs the benchmark over corpus.topCharacters(options.top_n). Returns the report:
///   method, characters, threads, min_iou, params, wall_seconds,
///   domain {rule, in_domain, outside},
///   inputs.<outline|font> {overall, by_stroke_count {"1-4","5-8","9-12","13+"},
///                          by_domain {in_domain, outside}, failures, errors, no_input,
///                          failure_examples[], worst[]}  (groups are Aggregate::toJson),
///   skipped[] (characters whose ground truth could not be rendered).
/// Only the decompose call is timed. A DecomposeError counts as zero predicted strokes
/// ("failures"); any other exception from decomposing or scoring does too ("errors").
/// Throws std::invalid_argument for bad options.
nlohmann::json runDecomposeBench(const corpus::Corpus& corpus,
                                 const DecomposeBenchOptions& options);

/// Same over an explicit character list with the given stages (options.top_n is ignored).
nlohmann::json runDecomposeBench(const std::vector<std::string>& characters,
                                 const DecomposeBenchStages& stages,
                                 const DecomposeBenchOptions& options);

/// Ground-truth stroke-count bucket: "1-4", "5-8", "9-12" or "13+".
std::string strokeCountBucket(int truth_strokes);

/// The paper's domain, judged on the outline input's decomposition: at most 5 real
/// cross-corners and no holes.
bool inPaperDomain(const decompose::DecompositionResult& outline_result);

}  // namespace shufa::eval
