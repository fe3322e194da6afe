#include "sextant/core/intrinsics.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "sextant/core/error.h"

namespace sextant {
namespace {

std::vector<double> ParseValues(std::string_view text, std::string_view expected) {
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
      throw InputError(
          fmt::format("intrinsics: '{}' is not a number (expected {})", item, expected));
    }
    if (!std::isfinite(v)) throw InputError("intrinsics: " + item + " is not finite");
    values.push_back(v);
  }
  return values;
}

std::optional<CameraModel> ModelFromPrefix(std::string prefix) {
  std::transform(prefix.begin(), prefix.end(), prefix.begin(),
                 [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
  if (prefix == "FISHEYE") return CameraModel::kOpenCVFisheye;
  return CameraModelFromName(prefix);
}

// The form's parameters, in its COLMAP order (the names without spaces).
std::vector<std::string> FieldNames(CameraModel form) {
  std::vector<std::string> names;
  std::stringstream s{std::string(CameraModelParamNames(form))};
  for (std::string item; std::getline(s, item, ',');) {
    item.erase(std::remove(item.begin(), item.end(), ' '), item.end());
    names.push_back(item);
  }
  return names;
}

Camera InForm(const Camera& c) {
  Camera general = c;
  general.model = IntrinsicsForm(c.model);
  return general;
}

}  // namespace

Camera ParseIntrinsics(std::string_view text) {
  std::optional<CameraModel> model;
  if (const std::size_t colon = text.find(':'); colon != std::string_view::npos) {
    model = ModelFromPrefix(std::string(text.substr(0, colon)));
    if (!model) {
      throw InputError("intrinsics: " +
                       UnsupportedCameraModelText(std::string(text.substr(0, colon))));
    }
    text = text.substr(colon + 1);
  }
  const std::string expected = model ? std::string(CameraModelParamNames(*model))
                                     : "fx,fy,cx,cy[,k1,k2,p1,p2[,k3[,k4,k5,k6]]] or MODEL:params";
  std::vector<double> values = ParseValues(text, expected);
  if (!model) {
    switch (values.size()) {
      case 4:
        model = CameraModel::kPinhole;
        break;
      case 8:
        model = CameraModel::kOpenCV;
        break;
      case 9:
      case 12:
        model = CameraModel::kFullOpenCV;
        values.resize(12, 0.0);
        break;
      default:
        throw InputError(fmt::format(
            "intrinsics: expected 4 values (fx,fy,cx,cy), 8 (fx,fy,cx,cy,k1,k2,p1,p2), 9 (with "
            "k3) or 12 (k1-k6), or MODEL:params; got {}",
            values.size()));
    }
  }
  const int count = CameraModelNumParams(*model);
  if (static_cast<int>(values.size()) != count) {
    throw InputError(fmt::format("intrinsics: {} takes {} values ({}), got {}",
                                 CameraModelName(*model), count, CameraModelParamNames(*model),
                                 values.size()));
  }
  Camera c;
  try {
    c = Camera::FromParams(*model, 0, 0, values);
  } catch (const InputError& e) {
    throw InputError(std::string("intrinsics: ") + e.what());
  }
  if (!(c.fx > 0 && c.fy > 0)) throw InputError("intrinsics: fx and fy must be positive");
  if (!(c.cx >= 0 && c.cy >= 0)) throw InputError("intrinsics: cx and cy must be >= 0");
  return c;
}

CameraModel IntrinsicsForm(CameraModel model) {
  switch (model) {
    case CameraModel::kSimplePinhole:
    case CameraModel::kPinhole:
      return CameraModel::kPinhole;
    case CameraModel::kSimpleRadial:
    case CameraModel::kRadial:
    case CameraModel::kOpenCV:
      return CameraModel::kOpenCV;
    case CameraModel::kFullOpenCV:
      return CameraModel::kFullOpenCV;
    case CameraModel::kOpenCVFisheye:
    case CameraModel::kSimpleRadialFisheye:
    case CameraModel::kRadialFisheye:
      return CameraModel::kOpenCVFisheye;
    case CameraModel::kThinPrismFisheye:
      return CameraModel::kThinPrismFisheye;
  }
  return model;
}

std::string FormatIntrinsics(const Camera& c) {
  const Camera general = InForm(c);
  std::vector<double> values = general.ToParams();
  std::string prefix;
  if (general.IsFisheye()) {
    prefix = std::string(CameraModelName(general.model)) + ":";
  } else if (general.model == CameraModel::kFullOpenCV && c.k4 == 0 && c.k5 == 0 && c.k6 == 0) {
    values.resize(9);
  }
  std::string text = prefix;
  for (std::size_t i = 0; i < values.size(); ++i) {
    text += fmt::format("{}{:.12g}", i == 0 ? "" : ",", values[i]);
  }
  return text;
}

std::vector<std::string> IntrinsicsFieldNames(const Camera& c) {
  return FieldNames(IntrinsicsForm(c.model));
}

std::map<std::string, double> IntrinsicsFields(const Camera& c) {
  const Camera general = InForm(c);
  const std::vector<double> values = general.ToParams();
  const std::vector<std::string> names = FieldNames(general.model);
  std::map<std::string, double> fields;
  for (std::size_t i = 0; i < names.size(); ++i) fields[names[i]] = values[i];
  return fields;
}

Camera CameraFromFields(std::optional<CameraModel> model,
                        const std::map<std::string, double>& fields) {
  if (!model) {
    model = CameraModel::kPinhole;
    const auto given = [&](const char* name) {
      const auto it = fields.find(name);
      return it != fields.end() && it->second != 0;
    };
    for (const char* name : {"k1", "k2", "p1", "p2"}) {
      if (given(name)) model = CameraModel::kOpenCV;
    }
    for (const char* name : {"k3", "k4", "k5", "k6"}) {
      if (given(name)) model = CameraModel::kFullOpenCV;
    }
  }
  const CameraModel form = IntrinsicsForm(*model);
  const std::vector<std::string> names = FieldNames(form);
  for (const auto& [name, value] : fields) {
    if (value != 0 && std::find(names.begin(), names.end(), name) == names.end()) {
      throw InputError(fmt::format("intrinsics: {} has no field {} (its fields are {})",
                                   CameraModelName(*model), name, CameraModelParamNames(form)));
    }
  }
  std::vector<double> values;
  for (const std::string& name : names) {
    const auto it = fields.find(name == "f" ? "fx" : name);
    values.push_back(it == fields.end() ? 0.0 : it->second);
  }
  Camera c;
  try {
    c = Camera::FromParams(form, 0, 0, values);
  } catch (const InputError& e) {
    throw InputError(std::string("intrinsics: ") + e.what());
  }
  if (form != *model) {
    // A single-focal or radial-only model: its own parameters must describe the camera.
    c.model = *model;
    if (std::string problem = c.ValidateIntrinsics(); !problem.empty()) {
      throw InputError("intrinsics: " + problem);
    }
  }
  return c;
}

}  // namespace sextant
