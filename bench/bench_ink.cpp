// Ink fidelity: how closely what the robot would write matches the input. Each
// character of Jun Da ranks 1..N is rendered from the gkai00mp font at 160 px, decomposed,
// ordered, classified, planned in a style on the default arm, and its ink (the pen's path
// pressed to the planned depth, read back through the pen curve) drawn in the input's frame
// (render::paperView); IoU and the symmetric Chamfer distance between that ink and the
// input's ink are averaged per style.
// usage: shufa-bench-ink [--top N] [--style NAME]... [--anchors K] [--skeleton] [--threads N]
//                        [--examples DIR]
//                        [--out FILE]
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <fstream>
#include <iostream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>

#include "codec/codec.hpp"
#include "control/input.hpp"
#include "corpus/corpus.hpp"
#include "math/parallel.hpp"
#include "order/order.hpp"
#include "pipeline/read_page.hpp"
#include "render/render.hpp"
#include "style/style.hpp"

namespace {

using namespace shufa;

struct Score {
  double iou = 0, chamfer_px = 0;
};

/// Mean distance from each ink pixel of `a` to the nearest ink pixel of `b` (ink: 0).
double meanDistance(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat distance;
  cv::distanceTransform(b, distance, cv::DIST_L2, cv::DIST_MASK_PRECISE);  // 0 at b's ink
  double sum = 0;
  long count = 0;
  for (int y = 0; y < a.rows; ++y)
    for (int x = 0; x < a.cols; ++x)
      if (a.at<uchar>(y, x) == 0) {
        sum += distance.at<float>(y, x);
        ++count;
      }
  return count ? sum / count : 0;
}

Score score(const cv::Mat& written, const cv::Mat& input) {
  const cv::Mat a = written < 128, b = input < 128;  // 255 where ink
  const double both = cv::countNonZero(a & b), either = cv::countNonZero(a | b);
  cv::Mat ink_a = 255 - a, ink_b = 255 - b;  // ink 0 for the distance transform
  return {either > 0 ? both / either : 0,
          (meanDistance(ink_a, ink_b) + meanDistance(ink_b, ink_a)) / 2};
}

double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / v.size();
}
double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  int top = 3500, threads = 2;
  bool skeleton = false;  // --skeleton: every stroke follows its own skeleton (no style)
  control::PlanParams plan_params;
  std::vector<std::string> styles;
  std::string out_path, examples_dir;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--skeleton") {
      skeleton = true;
      continue;
    }
    if (i + 1 >= argc) {
      std::cerr << "shufa-bench-ink: " << arg << " needs a value\n";
      return 2;
    }
    const std::string value = argv[++i];
    if (arg == "--top") {
      top = std::clamp(std::atoi(value.c_str()), 1, 3500);  // rarer characters: evaluation only
    } else if (arg == "--style") {
      styles.push_back(value);
    } else if (arg == "--threads") {
      threads = std::max(1, std::atoi(value.c_str()));
    } else if (arg == "--anchors") {
      plan_params.style_anchors = std::clamp(std::atoi(value.c_str()), 1, 64);
    } else if (arg == "--out") {
      out_path = value;
    } else if (arg == "--examples") {
      examples_dir = value;
    } else {
      std::cerr << "shufa-bench-ink: unknown option " << arg << "\n";
      return 2;
    }
  }
  if (styles.empty()) styles = {"kai-mean", "kai-bold"};
  const control::Arm arm = control::readArm(control::defaultArmPath());
  const corpus::Corpus corpus(corpus::defaultSources());
  const auto order_model = order::StrokeOrderModel::load(order::defaultModelPath());
  const auto classifier = learn::StrokeClassifier::load(learn::defaultClassifierPath());
  const std::vector<std::string> characters = corpus.topCharacters(top);
  const std::vector<std::string> example_characters = {"永", "十", "国", "我"};

  nlohmann::json report = {{"characters", characters.size()},
                           {"input", "gkai00mp font, 160 px"},
                           {"arm", arm.name},
                           {"styles", nlohmann::json::array()}};
  for (const std::string& style_name : styles) {
    const style::Style style =
        style::readStyle(style::findStyleFile(style_name, style::userStylesDir("")));
    std::vector<double> ious(characters.size(), -1), chamfers(characters.size(), -1);
    std::mutex failures_lock;
    std::map<std::string, int> failures;
    const auto fail = [&](const std::string& why) {
      std::lock_guard lock(failures_lock);
      ++failures[why];
    };
    math::parallelFor(characters.size(), threads, [&](size_t i) {
      const corpus::GroundTruth truth = corpus.render(characters[i], 160);
      if (truth.font_image.empty()) return fail("no glyph");
      pipeline::PageReading reading;
      try {
        reading = pipeline::readPage(truth.font_image, {}, {&order_model, &classifier});
      } catch (const std::exception&) {
        return fail("decomposition failed");
      }
      auto inputs = control::charactersOf(reading.page, reading.predictions);
      if (skeleton)
        for (auto& c : inputs)
          for (auto& s : c.strokes) s.type.clear();
      control::JobPlan plan;
      try {
        plan = control::planJob(inputs, style, arm, plan_params);
      } catch (const std::exception&) {
        return fail("planning failed");
      }
      if (!plan.preflight.ok) return fail("preflight failed");
      std::vector<cv::Rect2d> boxes;
      for (const auto& c : inputs) boxes.push_back(c.box_px);
      const cv::Mat paper =
          render::paperView(render::inkUpTo(arm, plan.program, plan.program.duration_s), boxes,
                            plan_params.layout, truth.font_image.size());
      const Score s = score(paper, truth.font_image);
      ious[i] = s.iou;
      chamfers[i] = s.chamfer_px;
      if (!examples_dir.empty() && std::find(example_characters.begin(), example_characters.end(),
                                             characters[i]) != example_characters.end()) {
        cv::Mat side;
        cv::hconcat(truth.font_image, paper, side);
        codec::writePng(examples_dir + "/ink-" + style_name + "-" + std::to_string(i + 1) + ".png",
                        side);
      }
    });
    std::vector<double> iou, chamfer;
    for (size_t i = 0; i < characters.size(); ++i) {
      if (ious[i] < 0) continue;
      iou.push_back(ious[i]);
      chamfer.push_back(chamfers[i]);
    }
    nlohmann::json entry = {{"style", skeleton ? "own skeletons" : style_name},
                            {"style_anchors", plan_params.style_anchors},
                            {"scored", iou.size()},
                            {"failures", failures},
                            {"mean_iou", mean(iou)},
                            {"median_iou", median(iou)},
                            {"share_iou_at_least_0.7", 0.0},
                            {"mean_chamfer_px", mean(chamfer)},
                            {"median_chamfer_px", median(chamfer)}};
    long good = 0;
    for (double x : iou) good += x >= 0.7;
    entry["share_iou_at_least_0.7"] = iou.empty() ? 0.0 : double(good) / iou.size();
    std::cerr << entry.dump() << "\n";
    report["styles"].push_back(entry);
  }
  const std::string text = report.dump(1);
  std::cout << text << "\n";
  if (!out_path.empty()) std::ofstream(out_path) << text << "\n";
  return 0;
}
