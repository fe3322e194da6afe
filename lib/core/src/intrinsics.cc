#include "sextant/core/intrinsics.h"

#include <fmt/format.h>

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "sextant/core/error.h"

namespace sextant {

Camera ParseIntrinsics(std::string_view text) {
  std::vector<double> values;
  std::stringstream s{std::string(text)};
  for (std::string item; std::getline(s, item, ',');) {
    std::size_t used = 0;
    double v = 0;
    try {
      v = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != item.size()) {
      throw InputError("intrinsics: '" + item +
                       "' is not a number (expected fx,fy,cx,cy[,k1,k2,p1,p2])");
    }
    if (!std::isfinite(v)) throw InputError("intrinsics: " + item + " is not finite");
    values.push_back(v);
  }
  if (values.size() != 4 && values.size() != 8) {
    throw InputError(fmt::format(
        "intrinsics: expected 4 values (fx,fy,cx,cy) or 8 (fx,fy,cx,cy,k1,k2,p1,p2), got {}",
        values.size()));
  }
  Camera c;
  c.model = values.size() == 4 ? CameraModel::kPinhole : CameraModel::kOpenCV;
  c.fx = values[0], c.fy = values[1], c.cx = values[2], c.cy = values[3];
  if (values.size() == 8) c.k1 = values[4], c.k2 = values[5], c.p1 = values[6], c.p2 = values[7];
  if (!(c.fx > 0 && c.fy > 0)) throw InputError("intrinsics: fx and fy must be positive");
  if (!(c.cx >= 0 && c.cy >= 0)) throw InputError("intrinsics: cx and cy must be >= 0");
  return c;
}

std::string FormatIntrinsics(const Camera& c) {
  return fmt::format("{:.12g},{:.12g},{:.12g},{:.12g},{:.12g},{:.12g},{:.12g},{:.12g}", c.fx, c.fy,
                     c.cx, c.cy, c.k1, c.k2, c.p1, c.p2);
}

std::map<std::string, double> IntrinsicsFields(const Camera& c) {
  return {{"fx", c.fx}, {"fy", c.fy}, {"cx", c.cx}, {"cy", c.cy},
          {"k1", c.k1}, {"k2", c.k2}, {"p1", c.p1}, {"p2", c.p2}};
}

}  // namespace sextant
