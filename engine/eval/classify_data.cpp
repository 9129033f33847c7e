#include "eval/classify_data.hpp"

#include "eval/eval.hpp"
#include "math/parallel.hpp"

namespace shufa::eval {
namespace {

struct CharacterData {
  std::vector<learn::LabeledStroke> medians, decomposed;
  int unmatched = 0;
  bool ok = false;
};

CharacterData dataOf(const corpus::Corpus& corpus, const std::string& character,
                     const decompose::DecomposeParams& params, const std::string& input) {
  CharacterData data;
  const corpus::GroundTruth truth = corpus.render(character, 160);
  if (truth.type_names.size() != truth.stroke_masks.size() || truth.type_names.empty()) {
    return data;
  }
  const cv::Mat& image = input == "font" ? truth.font_image : truth.outline_image;
  if (image.empty()) return data;
  decompose::DecompositionResult result;
  try {
    result = decompose::decompose(image, params);
  } catch (const decompose::DecomposeError&) {
    return data;
  }
  const auto& transform = result.transform;
  for (size_t i = 0; i < truth.medians.size(); ++i) {
    std::vector<cv::Point2d> working;
    for (const auto& p : truth.medians[i])
      working.push_back((p - transform.offset) / transform.scale);
    if (working.size() < 2) continue;
    data.medians.push_back(
        {learn::strokeFeatures(working), truth.type_names[i], character, "median"});
  }
  std::vector<cv::Mat> masks;
  for (const auto& s : result.strokes) masks.push_back(s.mask_input);
  const CharacterScore score = scoreCharacter(masks, truth.stroke_masks);
  std::vector<int> truth_of(result.strokes.size(), -1);
  for (size_t t = 0; t < score.truth_to_predicted.size(); ++t) {
    if (score.truth_to_predicted[t] >= 0)
      truth_of[score.truth_to_predicted[t]] = static_cast<int>(t);
  }
  for (size_t k = 0; k < result.strokes.size(); ++k) {
    if (truth_of[k] < 0 || result.strokes[k].skeleton_working.size() < 2) {
      ++data.unmatched;
      continue;
    }
    data.decomposed.push_back({learn::strokeFeatures(result.strokes[k]),
                               truth.type_names[truth_of[k]], character, "decomposed"});
  }
  data.ok = true;
  return data;
}

}  // namespace

ClassifyData classifyData(const corpus::Corpus& corpus, const std::vector<std::string>& characters,
                          const decompose::DecomposeParams& params, const std::string& input,
                          int threads) {
  std::vector<CharacterData> per(characters.size());
  math::parallelFor(characters.size(), threads, [&](size_t i) {
    try {
      per[i] = dataOf(corpus, characters[i], params, input);
    } catch (const std::exception&) {
      per[i] = {};  // counted as skipped
    }
  });
  ClassifyData data;
  for (size_t i = 0; i < characters.size(); ++i) {
    if (!per[i].ok) {
      data.skipped.push_back(characters[i]);
      continue;
    }
    ++data.characters;
    data.unmatched_strokes += per[i].unmatched;
    for (auto& s : per[i].medians) data.medians.push_back(std::move(s));
    for (auto& s : per[i].decomposed) data.decomposed.push_back(std::move(s));
  }
  return data;
}

}  // namespace shufa::eval
