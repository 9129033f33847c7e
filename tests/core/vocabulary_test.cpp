// The shared stroke vocabulary against cnchar's own table and the FNV-1a test vectors.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "core/vocabulary.hpp"
#include "corpus/corpus.hpp"

namespace shufa::core {
namespace {

TEST(Vocabulary, PaperClassesOfCncharNames) {
  EXPECT_EQ(paperClasses(), (std::vector<std::string>{"horizontal", "vertical", "left-falling",
                                                      "right-falling", "point"}));
  EXPECT_EQ(paperClassOf("横"), "horizontal");
  EXPECT_EQ(paperClassOf("竖"), "vertical");
  EXPECT_EQ(paperClassOf("撇"), "left-falling");
  EXPECT_EQ(paperClassOf("捺"), "right-falling");
  EXPECT_EQ(paperClassOf("点"), "point");
  EXPECT_EQ(paperClassOf("点2"), "point");
  EXPECT_EQ(paperClassOf("point"), "point");
  EXPECT_FALSE(paperClassOf("提").has_value());
  EXPECT_FALSE(paperClassOf("横折").has_value());
  EXPECT_FALSE(paperClassOf("横撇|横钩").has_value());
  EXPECT_EQ(primitiveOf("left-falling"), "撇");
  EXPECT_EQ(primitiveOf("横折"), "横折");
}

/// How often each stroke name occurs in cnchar-order's table (every character of
/// hanzi-writer-data, exported by tools/export-stroke-types.js at build time).
std::map<std::string, int> cncharNameCounts() {
  std::ifstream in(corpus::defaultSources().types_tsv);
  EXPECT_TRUE(in) << corpus::defaultSources().types_tsv;
  std::map<std::string, int> counts;
  std::string line;
  while (std::getline(in, line)) {
    std::stringstream names(line.substr(line.find('\t') + 1));
    std::string name;
    while (std::getline(names, name, ',')) ++counts[name];
  }
  return counts;
}

TEST(Vocabulary, StrokeTypesAreCncharsMostFrequentFirst) {
  const auto counts = cncharNameCounts();
  const auto& types = strokeTypes();
  EXPECT_EQ(std::set<std::string>(types.begin(), types.end()).size(), types.size());
  std::set<std::string> from_cnchar;
  for (const auto& [name, count] : counts) from_cnchar.insert(name);
  EXPECT_EQ(std::set<std::string>(types.begin(), types.end()), from_cnchar);
  for (size_t i = 1; i < types.size(); ++i) {
    EXPECT_GE(counts.at(types[i - 1]), counts.at(types[i])) << types[i - 1] << " " << types[i];
  }
  // Every type maps to one of the five classes or to none; the five primitives are types.
  for (const auto& five : paperClasses()) {
    EXPECT_TRUE(from_cnchar.count(primitiveOf(five))) << five;
  }
}

TEST(Vocabulary, FoldsAreFnv1aOfTheUtf8Bytes) {
  // The FNV-1a 32-bit test vectors of the FNV reference: "a" 0xe40c292c, "foobar" 0xbf9cf968.
  EXPECT_EQ(foldOf("a", 1000), static_cast<int>(0xe40c292cu % 1000));
  EXPECT_EQ(foldOf("foobar", 1000), static_cast<int>(0xbf9cf968u % 1000));
  EXPECT_EQ(foldOf("", 7), static_cast<int>(2166136261u % 7));
  EXPECT_EQ(foldOf("永", 0), 0);  // no folds: one
  std::vector<int> count(5, 0);
  const corpus::Corpus corpus(corpus::defaultSources());
  for (const auto& c : corpus.topCharacters(200)) {
    const int fold = foldOf(c, 5);
    ASSERT_GE(fold, 0);
    ASSERT_LT(fold, 5);
    ++count[fold];
  }
  for (int n : count) EXPECT_GT(n, 20);  // 40 expected per fold
}

}  // namespace
}  // namespace shufa::core
