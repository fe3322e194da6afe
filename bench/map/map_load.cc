// Map load time for a 100k-keypoint map, against the floor of reading the same bytes from the
// page cache (the ratio is the cost of parsing and verifying).
#include <benchmark/benchmark.h>

#include <fstream>
#include <random>

#include "sextant/map/map_file.h"

namespace {

const std::filesystem::path& MapPath() {
  static const std::filesystem::path path = [] {
    sextant::KeypointMap map;
    map.extractor = {"opencv-sift", "4.6.0", "bench"};
    map.settings_json = "{}";
    map.images.push_back(
        {"a.jpg", {sextant::CameraModel::kPinhole, 640, 480, 500, 500, 320, 240}, {}});
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> u(-5, 5);
    constexpr int kKeypoints = 100000, kViews = 5;
    map.descriptor_offsets = {0};
    map.observation_offsets = {0};
    for (int i = 0; i < kKeypoints; ++i) {
      map.positions.push_back({u(rng), u(rng), u(rng)});
      map.normals.push_back({0, 0, 1});
      map.num_visible.push_back(kViews + 2);
      map.num_detected.push_back(kViews);
      for (int d = 0; d < sextant::kDescriptorSize; ++d)
        map.descriptors.push_back(static_cast<std::uint8_t>(rng()));
      map.descriptor_offsets.push_back(static_cast<std::uint32_t>(i + 1));
      for (int v = 0; v < kViews; ++v) map.observations.push_back({0, 1, 2, 3, 4});
      map.observation_offsets.push_back(static_cast<std::uint32_t>(map.observations.size()));
    }
    map.points_in = kKeypoints * 3;
    const auto p = std::filesystem::temp_directory_path() / "sextant_bench_100k.smap";
    sextant::WriteMap(map, p);
    return p;
  }();
  return path;
}

void BM_ReadMap100k(benchmark::State& state) {
  const auto& path = MapPath();
  for (auto _ : state) {
    sextant::KeypointMap map = sextant::ReadMap(path);
    benchmark::DoNotOptimize(map.positions.data());
  }
  state.SetLabel(std::to_string(std::filesystem::file_size(path) >> 20) + " MiB");
}
BENCHMARK(BM_ReadMap100k)->Unit(benchmark::kMillisecond);

// Baseline: the same file read into memory, nothing parsed or verified.
void BM_ReadBytesBaseline(benchmark::State& state) {
  const auto& path = MapPath();
  for (auto _ : state) {
    std::ifstream in(path, std::ios::binary);
    std::string bytes(std::filesystem::file_size(path), '\0');
    in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    benchmark::DoNotOptimize(bytes.data());
  }
}
BENCHMARK(BM_ReadBytesBaseline)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
