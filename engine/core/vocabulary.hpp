// The stroke vocabulary every module shares: the paper's five classes, cnchar's stroke
// types, and the split of characters into folds for held-out measurement.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace shufa::core {

/// The paper's five classes, in this order: horizontal, vertical, left-falling,
/// right-falling, point.
const std::vector<std::string>& paperClasses();

/// The five-class name of a cnchar stroke name: 横 horizontal, 竖 vertical, 撇 left-falling,
/// 捺 right-falling, 点 and 点2 point; a five-class name is its own; nullopt for every other
/// type (提, 横折, ...).
std::optional<std::string> paperClassOf(const std::string& type_name);

/// The cnchar primitive a five-class name stands for (horizontal 横, vertical 竖,
/// left-falling 撇, right-falling 捺, point 点); any other name as it is.
std::string primitiveOf(const std::string& type_name);

/// cnchar-order's 26 stroke types, most frequent first (over the characters of
/// hanzi-writer-data). "a|b" is one type with two names and is written so.
const std::vector<std::string>& strokeTypes();

/// The fold (0 .. folds-1) a character belongs to: a hash of its UTF-8 bytes, stable across
/// runs, compilers and machines, so that every benchmark holds out the same characters.
int foldOf(const std::string& character, int folds);

}  // namespace shufa::core
