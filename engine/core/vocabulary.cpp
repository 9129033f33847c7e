#include "core/vocabulary.hpp"

#include <algorithm>
#include <array>
#include <cstdint>

namespace shufa::core {
namespace {

// The paper's five classes and the cnchar stroke each stands for, in paperClasses() order.
constexpr std::array<std::pair<const char*, const char*>, 5> kPrimitives = {
    {{"horizontal", "横"},
     {"vertical", "竖"},
     {"left-falling", "撇"},
     {"right-falling", "捺"},
     {"point", "点"}}};

}  // namespace

const std::vector<std::string>& paperClasses() {
  static const std::vector<std::string> classes = [] {
    std::vector<std::string> names;
    for (const auto& [five, cnchar] : kPrimitives) names.push_back(five);
    return names;
  }();
  return classes;
}

std::optional<std::string> paperClassOf(const std::string& type_name) {
  // cnchar names a second, slanted dot form 点2; both are the paper's point stroke.
  if (type_name == "点2") return "point";
  for (const auto& [five, cnchar] : kPrimitives) {
    if (type_name == cnchar || type_name == five) return five;
  }
  return std::nullopt;
}

std::string primitiveOf(const std::string& type_name) {
  for (const auto& [five, cnchar] : kPrimitives) {
    if (type_name == five) return cnchar;
  }
  return type_name;
}

const std::vector<std::string>& strokeTypes() {
  // clang-format off
  static const std::vector<std::string> types = {
      "横", "竖", "撇", "点", "横折", "捺", "横撇|横钩", "提", "横折钩", "竖钩", "点2", "撇折",
      "竖弯钩", "竖提", "竖弯", "斜钩|卧钩", "竖折折钩", "撇点", "横折折折钩|横撇弯钩", "横斜钩",
      "横折折撇", "横折提", "弯钩", "横折折|横折弯", "竖折撇|竖折折", "横折折折"};
  // clang-format on
  return types;
}

int foldOf(const std::string& character, int folds) {
  // FNV-1a: unlike std::hash, the same on every standard library.
  std::uint32_t hash = 2166136261u;
  for (unsigned char c : character) hash = (hash ^ c) * 16777619u;
  return static_cast<int>(hash % static_cast<std::uint32_t>(std::max(1, folds)));
}

}  // namespace shufa::core
