// SVG path data -> closed polygons. Make Me a Hanzi paths only use absolute M L Q C Z, but
// the parser also takes relative commands and H/V so hand-written or re-exported paths work.
#include <cctype>
#include <charconv>
#include <cmath>
#include <string>
#include <string_view>
#include <vector>

#include "corpus/corpus.hpp"

namespace shufa::corpus {
namespace {

// Longest stretch of input quoted in error messages; stroke paths run to a few hundred chars.
constexpr std::size_t kMaxQuotedChars = 60;
// Guards against absurd tolerances turning one curve into millions of points.
constexpr int kMaxSegmentsPerCurve = 4096;

std::string quoted(std::string_view text) {
  if (text.size() <= kMaxQuotedChars) return "'" + std::string(text) + "'";
  return "'" + std::string(text.substr(0, kMaxQuotedChars)) + "...'";
}

bool isSeparator(char c) { return std::isspace(static_cast<unsigned char>(c)) || c == ','; }

// Reads SVG path grammar: command letters and numbers where "1-2", "1.5.5" and "1e-3" are
// all valid number sequences, so numbers end where the grammar says, not at whitespace.
class PathTokenizer {
 public:
  explicit PathTokenizer(std::string_view data) : data_(data) {}

  void skipSeparators() {
    while (pos_ < data_.size() && isSeparator(data_[pos_])) ++pos_;
  }
  bool atEnd() {
    skipSeparators();
    return pos_ >= data_.size();
  }
  bool nextIsNumber() {
    skipSeparators();
    if (pos_ >= data_.size()) return false;
    const char c = data_[pos_];
    return std::isdigit(static_cast<unsigned char>(c)) || c == '-' || c == '+' || c == '.';
  }
  char readCommand() {
    skipSeparators();
    const char c = data_[pos_];
    if (!std::isalpha(static_cast<unsigned char>(c))) fail("expected a command letter");
    ++pos_;
    return c;
  }
  double readNumber(char command) {
    if (!nextIsNumber()) {
      fail(std::string("command '") + command + "' is missing a coordinate");
    }
    const std::size_t start = pos_;
    std::size_t end = pos_;
    if (data_[end] == '+' || data_[end] == '-') ++end;
    bool digits = false;
    while (end < data_.size() && std::isdigit(static_cast<unsigned char>(data_[end]))) {
      ++end;
      digits = true;
    }
    if (end < data_.size() && data_[end] == '.') {
      ++end;
      while (end < data_.size() && std::isdigit(static_cast<unsigned char>(data_[end]))) {
        ++end;
        digits = true;
      }
    }
    if (!digits) fail("malformed number");
    if (end < data_.size() && (data_[end] == 'e' || data_[end] == 'E')) {
      std::size_t exponent_end = end + 1;
      if (exponent_end < data_.size() && (data_[exponent_end] == '+' || data_[exponent_end] == '-'))
        ++exponent_end;
      const std::size_t exponent_digits_start = exponent_end;
      while (exponent_end < data_.size() &&
             std::isdigit(static_cast<unsigned char>(data_[exponent_end])))
        ++exponent_end;
      if (exponent_end == exponent_digits_start) fail("malformed exponent");
      end = exponent_end;
    }
    // from_chars rejects a leading '+', so skip it.
    const std::size_t parse_start = data_[start] == '+' ? start + 1 : start;
    double value = 0;
    const auto result = std::from_chars(data_.data() + parse_start, data_.data() + end, value);
    if (result.ec != std::errc() || result.ptr != data_.data() + end || !std::isfinite(value))
      fail("malformed number");
    pos_ = end;
    return value;
  }

  [[noreturn]] void fail(const std::string& what) const {
    throw CorpusError("SVG path: " + what + " at offset " + std::to_string(pos_) + " in " +
                      quoted(data_));
  }

 private:
  std::string_view data_;
  std::size_t pos_ = 0;
};

// Segments so that a piecewise-linear curve stays within tolerance: the chord error of a
// segment of parameter length h is at most h^2 * max|B''| / 8 (Wang's formula).
int segmentsForSecondDerivative(double max_second_derivative, double tolerance) {
  const double segments = std::ceil(std::sqrt(max_second_derivative / (8.0 * tolerance)));
  if (!(segments >= 1.0)) return 1;
  return static_cast<int>(std::min<double>(segments, kMaxSegmentsPerCurve));
}

void appendQuadratic(Polygon& polygon, cv::Point2d p0, cv::Point2d p1, cv::Point2d p2,
                     double tolerance) {
  // B''(t) = 2 (p0 - 2 p1 + p2), constant.
  const int segments = segmentsForSecondDerivative(2.0 * cv::norm(p0 - 2.0 * p1 + p2), tolerance);
  for (int i = 1; i <= segments; ++i) {
    const double t = static_cast<double>(i) / segments;
    const double u = 1.0 - t;
    polygon.push_back(u * u * p0 + 2.0 * u * t * p1 + t * t * p2);
  }
}

void appendCubic(Polygon& polygon, cv::Point2d p0, cv::Point2d p1, cv::Point2d p2, cv::Point2d p3,
                 double tolerance) {
  // B''(t) = 6 ((1-t)(p0 - 2 p1 + p2) + t (p1 - 2 p2 + p3)): bounded by its end values.
  const double max_second_derivative =
      6.0 * std::max(cv::norm(p0 - 2.0 * p1 + p2), cv::norm(p1 - 2.0 * p2 + p3));
  const int segments = segmentsForSecondDerivative(max_second_derivative, tolerance);
  for (int i = 1; i <= segments; ++i) {
    const double t = static_cast<double>(i) / segments;
    const double u = 1.0 - t;
    polygon.push_back(u * u * u * p0 + 3.0 * u * u * t * p1 + 3.0 * u * t * t * p2 +
                      t * t * t * p3);
  }
}

// Keeps subpaths that enclose something; drops the repeated start point SVG paths close on.
void finishSubpath(Polygon& polygon, std::vector<Polygon>& polygons) {
  if (polygon.size() > 1 && polygon.front() == polygon.back()) polygon.pop_back();
  if (polygon.size() >= 3) polygons.push_back(std::move(polygon));
  polygon.clear();
}

}  // namespace

std::vector<Polygon> flattenSvgPath(const std::string& path_data, double tolerance) {
  if (!(tolerance > 0.0) || !std::isfinite(tolerance)) {
    throw CorpusError("SVG path: tolerance must be positive, got " + std::to_string(tolerance));
  }
  PathTokenizer tokens(path_data);
  std::vector<Polygon> polygons;
  Polygon current_polygon;
  cv::Point2d current_point(0, 0);
  cv::Point2d subpath_start(0, 0);
  bool have_subpath = false;

  while (!tokens.atEnd()) {
    const char command = tokens.readCommand();
    const char upper = static_cast<char>(std::toupper(static_cast<unsigned char>(command)));
    const bool relative = command != upper;
    const cv::Point2d origin = relative ? current_point : cv::Point2d(0, 0);
    if (!have_subpath && upper != 'M') tokens.fail("path must start with M");

    auto readPoint = [&](cv::Point2d base) {
      const double x = tokens.readNumber(command);
      const double y = tokens.readNumber(command);
      return base + cv::Point2d(x, y);
    };
    // A drawing command right after Z continues from the closed subpath's start.
    auto ensureOpenSubpath = [&] {
      if (current_polygon.empty()) current_polygon.push_back(current_point);
    };

    switch (upper) {
      case 'M': {
        finishSubpath(current_polygon, polygons);
        current_point = readPoint(origin);
        subpath_start = current_point;
        current_polygon.push_back(current_point);
        have_subpath = true;
        // Extra coordinate pairs after M are implicit line-tos (relative after m).
        while (tokens.nextIsNumber()) {
          current_point = readPoint(relative ? current_point : cv::Point2d(0, 0));
          current_polygon.push_back(current_point);
        }
        break;
      }
      case 'L':
        do {
          ensureOpenSubpath();
          current_point = readPoint(relative ? current_point : cv::Point2d(0, 0));
          current_polygon.push_back(current_point);
        } while (tokens.nextIsNumber());
        break;
      case 'H':
      case 'V':
        do {
          ensureOpenSubpath();
          const double value = tokens.readNumber(command);
          if (upper == 'H') {
            current_point.x = relative ? current_point.x + value : value;
          } else {
            current_point.y = relative ? current_point.y + value : value;
          }
          current_polygon.push_back(current_point);
        } while (tokens.nextIsNumber());
        break;
      case 'Q':
        do {
          ensureOpenSubpath();
          const cv::Point2d base = relative ? current_point : cv::Point2d(0, 0);
          const cv::Point2d control = readPoint(base);
          const cv::Point2d end = readPoint(base);
          appendQuadratic(current_polygon, current_point, control, end, tolerance);
          current_point = end;
        } while (tokens.nextIsNumber());
        break;
      case 'C':
        do {
          ensureOpenSubpath();
          const cv::Point2d base = relative ? current_point : cv::Point2d(0, 0);
          const cv::Point2d control1 = readPoint(base);
          const cv::Point2d control2 = readPoint(base);
          const cv::Point2d end = readPoint(base);
          appendCubic(current_polygon, current_point, control1, control2, end, tolerance);
          current_point = end;
        } while (tokens.nextIsNumber());
        break;
      case 'Z':
        if (tokens.nextIsNumber()) tokens.fail("Z takes no coordinates");
        finishSubpath(current_polygon, polygons);
        current_point = subpath_start;
        break;
      default:
        tokens.fail(std::string("unsupported command '") + command + "'");
    }
  }
  finishSubpath(current_polygon, polygons);
  return polygons;
}

}  // namespace shufa::corpus
