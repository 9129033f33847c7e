// Styles made from the corpus: the mean ground-truth median of every stroke type with its
// mean pen width (the default style), and a second style derived from it.
#pragma once

#include <string>

#include "corpus/corpus.hpp"
#include "style/style.hpp"

namespace shufa::eval {

/// Each type's medians of the top_n characters resampled to 15 points, taken relative to
/// their start, divided by the character's ink extent and averaged point by point; the
/// width at each point is twice the mean distance to the stroke mask's edge, in the same
/// units.
style::Style meanCorpusStyle(const corpus::Corpus& corpus, int top_n, int threads = 1);

/// A visibly different style from `base`: every stroke sheared forward by shear_rad (x += y
/// tan), stretched by x_stretch along x and written with width_factor times the width.
style::Style derivedStyle(const style::Style& base, const std::string& name, double shear_rad,
                          double x_stretch, double width_factor);

}  // namespace shufa::eval
