#include "sextant/features/extractor.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <opencv2/core/version.hpp>
#include <opencv2/features2d.hpp>

#include "sextant/core/error.h"
#include "sextant/features/sextant_sift.h"

namespace sextant {
namespace {

std::string_view NormalizationName(DescriptorNormalization n) {
  return n == DescriptorNormalization::kRootSift ? "rootsift" : "sift";
}

class OpenCvSiftExtractor final : public FeatureExtractor {
 public:
  explicit OpenCvSiftExtractor(const ExtractorOptions& options)
      : options_(options),
        sift_(cv::SIFT::create(options.max_features, options.num_octave_layers,
                               options.contrast_threshold, options.edge_threshold, options.sigma)) {
  }

  ExtractorInfo Info() const override {
    // max_features changes which keypoints exist, not what a descriptor means: not recorded.
    return {kOpenCvSiftName, CV_VERSION,
            fmt::format("layers={};contrast={};edge={};sigma={};descriptor={}",
                        options_.num_octave_layers, options_.contrast_threshold,
                        options_.edge_threshold, options_.sigma,
                        NormalizationName(options_.normalization))};
  }

  void Extract(const cv::Mat& gray, Features* features) override {
    CV_Assert(gray.type() == CV_8UC1);
    keypoints_.clear();
    sift_->detectAndCompute(gray, cv::noArray(), keypoints_, descriptors_);
    const std::size_t n = keypoints_.size();
    features->keypoints.resize(n);
    features->descriptors.resize(n * kDescriptorSize);
    for (std::size_t i = 0; i < n; ++i) {
      const cv::KeyPoint& k = keypoints_[i];
      features->keypoints[i] = {k.pt.x, k.pt.y, k.size, k.angle, k.response};
      const float* row = descriptors_.ptr<float>(static_cast<int>(i));
      std::uint8_t* out = features->descriptors.data() + i * kDescriptorSize;
      for (int d = 0; d < kDescriptorSize; ++d) out[d] = cv::saturate_cast<std::uint8_t>(row[d]);
      if (options_.normalization == DescriptorNormalization::kRootSift) {
        std::uint8_t sift[kDescriptorSize];
        std::copy(out, out + kDescriptorSize, sift);
        RootSiftFromSift(sift, out);
      }
    }
  }

 private:
  ExtractorOptions options_;
  cv::Ptr<cv::SIFT> sift_;
  std::vector<cv::KeyPoint> keypoints_;
  cv::Mat descriptors_;
};

}  // namespace

void ExtractorOptions::Check() const {
  if (implementation != kOpenCvSiftName && implementation != kSextantSiftName) {
    throw InputError(fmt::format("implementation: unknown extractor '{}' (known: {}, {})",
                                 implementation, kOpenCvSiftName, kSextantSiftName));
  }
  if (implementation == kSextantSiftName) sextant_sift.Check();
  if (max_features < 0) throw InputError("max_features must be >= 0");
  if (num_octave_layers < 1 || num_octave_layers > 10) {
    throw InputError("num_octave_layers must be in [1, 10]");
  }
  if (!(contrast_threshold > 0 && contrast_threshold < 1)) {
    throw InputError("contrast_threshold must be in (0, 1)");
  }
  if (!(edge_threshold > 1)) throw InputError("edge_threshold must be > 1");
  if (!(sigma > 0 && sigma < 10)) throw InputError("sigma must be in (0, 10)");
}

ExtractorOptions ExtractorOptionsFromInfo(const ExtractorInfo& info) {
  ExtractorOptions options;
  options.implementation = info.name;
  std::size_t start = 0;
  while (start < info.settings.size()) {
    std::size_t end = info.settings.find(';', start);
    if (end == std::string::npos) end = info.settings.size();
    const std::string item = info.settings.substr(start, end - start);
    start = end + 1;
    const std::size_t equals = item.find('=');
    if (equals == std::string::npos) {
      throw InputError(
          fmt::format("extractor settings '{}': '{}' is not key=value", info.settings, item));
    }
    const std::string key = item.substr(0, equals), value = item.substr(equals + 1);
    try {
      if (key == "layers") {
        options.num_octave_layers = std::stoi(value);
      } else if (key == "contrast") {
        options.contrast_threshold = std::stod(value);
      } else if (key == "edge") {
        options.edge_threshold = std::stod(value);
      } else if (key == "sigma") {
        options.sigma = std::stod(value);
      } else if (key == "first_octave") {
        options.sextant_sift.first_octave = std::stoi(value);
      } else if (key == "descriptor") {
        if (value == "rootsift") {
          options.normalization = DescriptorNormalization::kRootSift;
        } else if (value != "sift") {
          throw InputError("unknown descriptor");
        }
      } else {
        throw InputError("unknown key");
      }
    } catch (const std::exception&) {
      throw InputError(
          fmt::format("extractor settings '{}': cannot use '{}'", info.settings, item));
    }
  }
  options.Check();
  return options;
}

namespace {

// The settings without sextant-sift's first octave.
std::string SettingsBesideFirstOctave(const std::string& settings) {
  std::string kept;
  std::size_t start = 0;
  while (start <= settings.size()) {
    std::size_t end = settings.find(';', start);
    if (end == std::string::npos) end = settings.size();
    const std::string item = settings.substr(start, end - start);
    if (item.rfind("first_octave=", 0) != 0) kept += item + ";";
    start = end + 1;
  }
  return kept;
}

}  // namespace

bool DescriptorsComparable(const ExtractorInfo& map, const ExtractorInfo& query) {
  if (map == query) return true;
  return map.name == kSextantSiftName && query.name == map.name && query.version == map.version &&
         SettingsBesideFirstOctave(map.settings) == SettingsBesideFirstOctave(query.settings);
}

ExtractorOptions TrackerExtractorOptions(const ExtractorInfo& map) {
  ExtractorOptions options = ExtractorOptionsFromInfo(map);
  options.sextant_sift.first_octave = std::max(options.sextant_sift.first_octave, 0);
  return options;
}

std::unique_ptr<FeatureExtractor> CreateFeatureExtractor(const ExtractorOptions& options) {
  options.Check();
  if (options.implementation == kSextantSiftName) {
    return std::make_unique<SextantSiftExtractor>(options);
  }
  return std::make_unique<OpenCvSiftExtractor>(options);
}

void RootSiftFromSift(const std::uint8_t* sift, std::uint8_t* root_sift) {
  int sum = 0;
  for (int d = 0; d < kDescriptorSize; ++d) sum += sift[d];
  if (sum == 0) {
    std::fill(root_sift, root_sift + kDescriptorSize, std::uint8_t{0});
    return;
  }
  // sqrt(d / sum) has unit L2 norm; 512 matches the byte scale of SIFT descriptors.
  for (int d = 0; d < kDescriptorSize; ++d) {
    const double v = 512.0 * std::sqrt(static_cast<double>(sift[d]) / sum);
    root_sift[d] = static_cast<std::uint8_t>(std::min(255.0, std::round(v)));
  }
}

}  // namespace sextant
