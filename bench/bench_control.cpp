// Robot-control benchmark: inverse kinematics throughput, image to a streamed-ready
// joint program for 10-stroke characters, and streaming overhead against the arm simulator at
// its fastest time scale. Characters: the first --characters of Jun Da ranks 1-3,500 with 10
// strokes, rendered from the gkai00mp font at 160 px.
// usage: shufa-bench-control [--characters N] [--out FILE]
#include <algorithm>
#include <chrono>
#include <fstream>
#include <iostream>
#include <numbers>
#include <random>
#include <string>

#include <nlohmann/json.hpp>

#include "armsim/simulator.hpp"
#include "control/input.hpp"
#include "control/plan.hpp"
#include "corpus/corpus.hpp"
#include "dispatch/dispatch.hpp"
#include "learn/classify.hpp"
#include "order/order.hpp"

namespace {

using namespace shufa;
using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

double median(std::vector<double> values) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  return values[values.size() / 2];
}

/// IK solutions per second on random points of the default board, pressed and lifted.
nlohmann::json ikThroughput(const control::Arm& arm, bool numeric, int count) {
  const control::Board board;
  std::mt19937 random(7);
  std::uniform_real_distribution<double> u(0, 440), v(0, 80), height(-8, 55);
  std::vector<Eigen::Vector3d> targets;
  for (int i = 0; i < count; ++i)
    targets.push_back(board.pointAt({u(random), v(random)}, height(random)));
  int solved = 0;
  double worst_mm = 0;
  const auto start = Clock::now();
  for (const auto& target : targets) {
    const auto q = numeric ? control::inverseNumeric(arm, target, board.intoBoard())
                           : control::inverseKinematics(arm, target, board.intoBoard());
    if (!q) continue;
    ++solved;
    worst_mm =
        std::max(worst_mm, (control::forwardKinematics(arm, *q).translation() - target).norm());
  }
  const double seconds = secondsSince(start);
  return {{"solver", numeric ? "numeric" : "closed form"},
          {"points", count},
          {"solved", solved},
          {"solutions_per_s", solved / seconds},
          {"worst_error_mm", worst_mm}};
}

}  // namespace

int main(int argc, char** argv) {
  int wanted = 20;
  std::string out_path;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string arg = argv[i];
    if (arg == "--characters")
      wanted = std::stoi(argv[i + 1]);
    else if (arg == "--out")
      out_path = argv[i + 1];
  }
  const control::Arm arm = control::readArm(control::defaultArmPath());
  const style::Style style = style::readStyle(style::builtinStylesDir() + "/kai-mean.json");
  const corpus::Corpus corpus(corpus::defaultSources());
  const auto order_model = order::StrokeOrderModel::load(order::defaultModelPath());
  const auto classifier = learn::StrokeClassifier::load(learn::defaultClassifierPath());

  nlohmann::json report;
  report["ik"] = {ikThroughput(arm, false, 200000), ikThroughput(arm, true, 5000)};

  std::vector<double> decompose_ms, plan_ms, gcode_ms, total_ms, stream_s, lines_per_s;
  std::vector<std::string> used;
  long lines_streamed = 0;
  for (const std::string& character : corpus.topCharacters(3500)) {
    if (static_cast<int>(used.size()) >= wanted) break;
    if (corpus.record(character).medians.size() != 10) continue;
    const corpus::GroundTruth truth = corpus.render(character, 160);
    if (truth.font_image.empty()) continue;
    const auto start = Clock::now();
    decompose::PageDecomposition page;
    try {
      page = decompose::decomposePage(truth.font_image);
    } catch (const std::exception&) {
      continue;
    }
    std::vector<std::vector<learn::Prediction>> predictions;
    for (auto& result : page.characters) {
      order::orderStrokes(result, &order_model);
      predictions.push_back(learn::classifyStrokes(result, classifier));
    }
    const auto planned = Clock::now();
    const control::JobPlan plan =
        control::planJob(control::charactersOf(page, predictions), style, arm);
    if (!plan.preflight.ok) {
      std::cerr << character << ": " << plan.preflight.message << "\n";
      continue;
    }
    const auto coded = Clock::now();
    const std::vector<std::string> lines = control::toGcode(arm, plan.program);
    decompose_ms.push_back(std::chrono::duration<double, std::milli>(planned - start).count());
    plan_ms.push_back(std::chrono::duration<double, std::milli>(coded - planned).count());
    gcode_ms.push_back(secondsSince(coded) * 1000);
    total_ms.push_back(secondsSince(start) * 1000);
    used.push_back(character);

    armsim::SimulatorOptions options;
    options.time_scale = 0;
    options.rx_buffer_bytes = 128;
    armsim::Simulator simulator(options);
    simulator.start();
    dispatch::Streamer streamer(
        dispatch::openTransport("tcp://127.0.0.1:" + std::to_string(simulator.port())));
    streamer.connect();
    const auto streaming = Clock::now();
    const auto result = streamer.stream(lines);
    const double seconds = secondsSince(streaming);
    if (result.outcome != dispatch::Outcome::Done) {
      std::cerr << character << ": streaming failed: " << result.error << "\n";
      continue;
    }
    stream_s.push_back(seconds);
    lines_per_s.push_back(lines.size() / seconds);
    lines_streamed += static_cast<long>(lines.size());
  }
  report["characters"] = used;
  report["image_to_program_ms"] = {{"decompose_order_classify", median(decompose_ms)},
                                   {"plan_and_preflight", median(plan_ms)},
                                   {"gcode", median(gcode_ms)},
                                   {"total", median(total_ms)}};
  report["streaming_time_scale_0_rx128"] = {{"median_job_s", median(stream_s)},
                                            {"median_lines_per_s", median(lines_per_s)},
                                            {"lines", lines_streamed}};
  const std::string text = report.dump(1);
  std::cout << text << "\n";
  if (!out_path.empty()) std::ofstream(out_path) << text << "\n";
  return used.empty() ? 1 : 0;
}
