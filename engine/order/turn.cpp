// Strokes turned about their frame's centre: a photo's turn undone before ordering.
#include <opencv2/imgproc.hpp>

#include <cmath>

#include "order/order.hpp"

namespace shufa::order {

std::vector<StrokeShape> turnedShapes(const std::vector<StrokeShape>& strokes, double angle_rad) {
  if (strokes.empty()) return {};
  const cv::Size size = strokes.front().mask.size();
  const cv::Point2d centre((size.width - 1) / 2.0, (size.height - 1) / 2.0);
  const double c = std::cos(angle_rad), s = std::sin(angle_rad);
  // p' = R (p - centre) + centre, R turning by angle_rad in the image frame (y down).
  const cv::Matx23d turn(c, -s, centre.x - c * centre.x + s * centre.y, s, c,
                         centre.y - s * centre.x - c * centre.y);
  std::vector<StrokeShape> turned;
  for (const auto& stroke : strokes) {
    StrokeShape shape;
    cv::warpAffine(stroke.mask, shape.mask, turn, size, cv::INTER_NEAREST, cv::BORDER_CONSTANT,
                   cv::Scalar(0));
    for (const auto& p : stroke.skeleton) {
      shape.skeleton.emplace_back(turn(0, 0) * p.x + turn(0, 1) * p.y + turn(0, 2),
                                  turn(1, 0) * p.x + turn(1, 1) * p.y + turn(1, 2));
    }
    turned.push_back(std::move(shape));
  }
  return turned;
}

}  // namespace shufa::order
