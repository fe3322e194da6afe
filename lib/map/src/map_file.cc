#include "sextant/map/map_file.h"

#include <fmt/format.h>
#include <xxhash.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>
#include <utility>
#include <vector>

#include "sextant/core/atomic_file.h"
#include "sextant/core/error.h"
#include "sextant/core/file_bytes.h"
#include "sextant/core/huge_pages.h"
#include "sextant/core/version.h"

namespace sextant {
namespace {

// Layout (little-endian), documented in docs/map-format.md:
//   magic[8] "SXTMAP\r\n", u32 version, u32 section_count, u64 file_size,
//   section_count x {u32 tag, u32 element_size, u64 count, u64 offset},
//   sections (each at a multiple of 64 bytes, zero padding between), u64 XXH3-64 of all before.
constexpr std::array<char, 8> kMagic = {'S', 'X', 'T', 'M', 'A', 'P', '\r', '\n'};
constexpr std::size_t kHeaderSize = 24;
constexpr std::size_t kSectionEntrySize = 24;
constexpr std::size_t kAlignment = 64;
constexpr std::uint32_t kMaxSections = 64;

constexpr std::uint32_t Tag(const char (&s)[5]) {
  return static_cast<std::uint32_t>(static_cast<unsigned char>(s[0])) |
         static_cast<std::uint32_t>(static_cast<unsigned char>(s[1])) << 8 |
         static_cast<std::uint32_t>(static_cast<unsigned char>(s[2])) << 16 |
         static_cast<std::uint32_t>(static_cast<unsigned char>(s[3])) << 24;
}
constexpr std::uint32_t kMeta = Tag("META");
constexpr std::uint32_t kPositions = Tag("POS3");
constexpr std::uint32_t kNormals = Tag("NRM3");
constexpr std::uint32_t kNumVisible = Tag("NVIS");
constexpr std::uint32_t kNumDetected = Tag("NDET");
constexpr std::uint32_t kDescriptorOffsets = Tag("DOFF");
constexpr std::uint32_t kDescriptors = Tag("DESC");
constexpr std::uint32_t kObservationOffsets = Tag("OOFF");
constexpr std::uint32_t kObservations = Tag("OBSV");
// Optional: the descriptor KD-trees (a map without them is indexed when it is loaded).
constexpr std::uint32_t kForestRoots = Tag("KDRT");
constexpr std::uint32_t kForestNodes = Tag("KDND");
constexpr std::uint32_t kForestRows = Tag("KDRW");

std::string TagName(std::uint32_t tag) {
  std::string s(4, ' ');
  for (int i = 0; i < 4; ++i) {
    const char c = static_cast<char>((tag >> (8 * i)) & 0xff);
    s[static_cast<std::size_t>(i)] = (c >= 32 && c < 127) ? c : '?';
  }
  return s;
}

struct Section {
  std::uint32_t tag;
  std::uint32_t element_size;
  std::uint64_t count;
  const void* data;
};

template <typename T>
void Put(std::string* out, T value) {
  out->append(reinterpret_cast<const char*>(&value), sizeof(T));
}

// A training camera's intrinsics in the metadata: fx fy cx cy k1 k2 p1 p2, then k3 k4 k5 k6 sx1
// sy1 for the models that have more (maps written before those models hold the first 8).
constexpr std::size_t kGeneralIntrinsics = 14;

std::vector<double> GeneralForm(const Camera& c) {
  std::vector<double> k = {c.fx, c.fy, c.cx, c.cy, c.k1, c.k2, c.p1, c.p2};
  const bool more = c.k3 != 0 || c.k4 != 0 || c.k5 != 0 || c.k6 != 0 || c.sx1 != 0 || c.sy1 != 0;
  if (more || c.IsFisheye() || c.model == CameraModel::kFullOpenCV) {
    k.insert(k.end(), {c.k3, c.k4, c.k5, c.k6, c.sx1, c.sy1});
  }
  return k;
}

Camera CameraFromGeneralForm(CameraModel model, int width, int height,
                             const std::vector<double>& k) {
  Camera c;
  c.model = model;
  c.width = width;
  c.height = height;
  c.fx = k[0], c.fy = k[1], c.cx = k[2], c.cy = k[3];
  c.k1 = k[4], c.k2 = k[5], c.p1 = k[6], c.p2 = k[7];
  if (k.size() == kGeneralIntrinsics) {
    c.k3 = k[8], c.k4 = k[9], c.k5 = k[10], c.k6 = k[11], c.sx1 = k[12], c.sy1 = k[13];
  }
  return c;
}

nlohmann::json MetaJson(const KeypointMap& map) {
  nlohmann::json images = nlohmann::json::array();
  for (const TrainingImage& im : map.images) {
    const Camera& c = im.camera;
    const Eigen::Quaterniond& q = im.cam_from_world.rotation;
    const Eigen::Vector3d& t = im.cam_from_world.translation;
    images.push_back({{"name", im.name},
                      {"model", CameraModelName(c.model)},
                      {"width", c.width},
                      {"height", c.height},
                      {"intrinsics", GeneralForm(c)},
                      {"cam_from_world", {q.w(), q.x(), q.y(), q.z(), t.x(), t.y(), t.z()}}});
  }
  nlohmann::json settings = nlohmann::json::object();
  if (!map.settings_json.empty()) settings = nlohmann::json::parse(map.settings_json);
  return {{"format", "sextant-map"},
          {"writer", fmt::format("sextant {} ({})", kVersion, kGitDescribe)},
          {"extractor",
           {{"name", map.extractor.name},
            {"version", map.extractor.version},
            {"settings", map.extractor.settings}}},
          {"points_in", map.points_in},
          {"keypoints", map.size()},
          {"observation_rms_px", map.observation_rms_px},
          {"settings", settings},
          {"images", images}};
}

}  // namespace

std::string SerializeMap(const KeypointMap& map) {
  if (std::string problem = map.Validate(); !problem.empty()) {
    throw InputError("refusing to write an inconsistent map: " + problem);
  }
  const std::string meta = MetaJson(map).dump();
  std::vector<Section> sections = {
      {kMeta, 1, meta.size(), meta.data()},
      {kPositions, 24, map.positions.size(), map.positions.data()},
      {kNormals, 12, map.normals.size(), map.normals.data()},
      {kNumVisible, 2, map.num_visible.size(), map.num_visible.data()},
      {kNumDetected, 2, map.num_detected.size(), map.num_detected.data()},
      {kDescriptorOffsets, 4, map.descriptor_offsets.size(), map.descriptor_offsets.data()},
      {kDescriptors, kDescriptorSize, map.num_descriptors(), map.descriptors.data()},
      {kObservationOffsets, 4, map.observation_offsets.size(), map.observation_offsets.data()},
      {kObservations, sizeof(KeypointObservation), map.observations.size(),
       map.observations.data()},
  };
  if (!map.forest.empty()) {
    const DescriptorForest& f = map.forest;
    sections.push_back({kForestRoots, 4, f.roots.size(), f.roots.data()});
    sections.push_back({kForestNodes, sizeof(ForestNode), f.nodes.size(), f.nodes.data()});
    sections.push_back({kForestRows, 4, f.rows.size(), f.rows.data()});
  }
  auto align = [](std::size_t n) { return (n + kAlignment - 1) / kAlignment * kAlignment; };
  std::size_t offset = align(kHeaderSize + sections.size() * kSectionEntrySize);
  std::vector<std::size_t> offsets;
  for (const Section& s : sections) {
    offsets.push_back(offset);
    offset = align(offset + s.element_size * s.count);
  }
  const std::size_t file_size = offset + sizeof(std::uint64_t);

  std::string out;
  out.reserve(file_size);
  out.append(kMagic.data(), kMagic.size());
  Put(&out, kMapFormatVersion);
  Put(&out, static_cast<std::uint32_t>(sections.size()));
  Put(&out, static_cast<std::uint64_t>(file_size));
  for (std::size_t i = 0; i < sections.size(); ++i) {
    Put(&out, sections[i].tag);
    Put(&out, sections[i].element_size);
    Put(&out, static_cast<std::uint64_t>(sections[i].count));
    Put(&out, static_cast<std::uint64_t>(offsets[i]));
  }
  for (std::size_t i = 0; i < sections.size(); ++i) {
    out.resize(offsets[i], '\0');
    out.append(static_cast<const char*>(sections[i].data),
               sections[i].element_size * sections[i].count);
  }
  out.resize(file_size - sizeof(std::uint64_t), '\0');
  Put(&out, static_cast<std::uint64_t>(XXH3_64bits(out.data(), out.size())));
  return out;
}

void WriteMap(const KeypointMap& map, const std::filesystem::path& path) {
  const std::string bytes = SerializeMap(map);
  WriteFileAtomically(path, [&](std::ostream& out) { out.write(bytes.data(), bytes.size()); });
}

namespace {

class MapParser {
 public:
  MapParser(std::string_view bytes, std::string name) : bytes_(bytes), name_(std::move(name)) {}

  KeypointMap Parse() {
    if (bytes_.size() < kHeaderSize + sizeof(std::uint64_t)) Fail("too short to be a map file");
    if (std::memcmp(bytes_.data(), kMagic.data(), kMagic.size()) != 0) {
      Fail("not a Sextant map (bad magic)");
    }
    const auto version = Get<std::uint32_t>(8);
    if (version != kMapFormatVersion) {
      Fail(fmt::format("map format version {} is not supported (this build reads {})", version,
                       kMapFormatVersion));
    }
    const auto section_count = Get<std::uint32_t>(12);
    const auto file_size = Get<std::uint64_t>(16);
    if (file_size != bytes_.size()) {
      Fail(fmt::format("file is {} bytes but its header says {} (truncated or extended?)",
                       bytes_.size(), file_size));
    }
    const std::size_t body = bytes_.size() - sizeof(std::uint64_t);
    const bool checksum_ok = Get<std::uint64_t>(body) == XXH3_64bits(bytes_.data(), body);
#ifndef FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION  // fuzzing: reach what the checksum guards
    if (!checksum_ok) Fail("checksum mismatch: the file is corrupted");
#else
    (void)checksum_ok;
#endif
    if (section_count > kMaxSections || kHeaderSize + section_count * kSectionEntrySize > body) {
      Fail(fmt::format("implausible section count {}", section_count));
    }
    for (std::uint32_t i = 0; i < section_count; ++i) {
      const std::size_t at = kHeaderSize + i * kSectionEntrySize;
      Entry e{Get<std::uint32_t>(at), Get<std::uint32_t>(at + 4), Get<std::uint64_t>(at + 8),
              Get<std::uint64_t>(at + 16)};
      // Bounds before anything is allocated: count * size must fit in the file after offset.
      if (e.element_size == 0 || e.offset > body || e.count > (body - e.offset) / e.element_size) {
        Fail(
            fmt::format("section {} claims {} elements of {} bytes at offset {}, beyond the "
                        "file",
                        TagName(e.tag), e.count, e.element_size, e.offset));
      }
      entries_.push_back(e);
    }

    KeypointMap map;
    ParseMeta(&map);
    Read(kPositions, 24, &map.positions);
    Read(kNormals, 12, &map.normals);
    Read(kNumVisible, 2, &map.num_visible);
    Read(kNumDetected, 2, &map.num_detected);
    Read(kDescriptorOffsets, 4, &map.descriptor_offsets);
    const Entry& desc = Find(kDescriptors, kDescriptorSize);
    const auto* first = reinterpret_cast<const std::uint8_t*>(bytes_.data() + desc.offset);
    map.descriptors.reserve(desc.count * kDescriptorSize);
    AdviseHugePages(map.descriptors.data(), desc.count * kDescriptorSize);
    map.descriptors.assign(first, first + desc.count * kDescriptorSize);  // no zero-fill first
    Read(kObservationOffsets, 4, &map.observation_offsets);
    Read(kObservations, sizeof(KeypointObservation), &map.observations);
    if (Has(kForestRoots)) {
      Read(kForestRoots, 4, &map.forest.roots);
      Read(kForestNodes, sizeof(ForestNode), &map.forest.nodes);
      Read(kForestRows, 4, &map.forest.rows);
    }
    if (std::string problem = map.Validate(); !problem.empty()) Fail("inconsistent: " + problem);
    if (!(map.observation_rms_px >= 0 && map.observation_rms_px < 1e6)) {
      map.observation_rms_px = ObservationRmsError(map);
    }
    return map;
  }

 private:
  struct Entry {
    std::uint32_t tag, element_size;
    std::uint64_t count, offset;
  };

  [[noreturn]] void Fail(const std::string& what) const { ThrowInputError(name_, what); }

  template <typename T>
  T Get(std::size_t offset) const {
    T value;
    std::memcpy(&value, bytes_.data() + offset, sizeof(T));
    return value;
  }

  bool Has(std::uint32_t tag) const {
    return std::any_of(entries_.begin(), entries_.end(),
                       [&](const Entry& e) { return e.tag == tag; });
  }

  const Entry& Find(std::uint32_t tag, std::uint32_t element_size) const {
    for (const Entry& e : entries_) {
      if (e.tag != tag) continue;
      if (e.element_size != element_size) {
        Fail(fmt::format("section {} has elements of {} bytes, expected {}", TagName(tag),
                         e.element_size, element_size));
      }
      return e;
    }
    Fail(fmt::format("section {} is missing", TagName(tag)));
  }

  template <typename T>
  void Read(std::uint32_t tag, std::uint32_t element_size, std::vector<T>* out) const {
    // Eigen's fixed-size vectors are plain arrays of scalars, safe to fill byte-wise.
    static_assert(sizeof(T) == 0 || std::is_trivially_destructible_v<T>);
    const Entry& e = Find(tag, element_size);
    ResizeWithHugePages(out, e.count);
    if (e.count == 0) return;  // an empty vector's data() may be null, which memcpy must not see
    std::memcpy(static_cast<void*>(out->data()), bytes_.data() + e.offset, e.count * element_size);
  }

  void ParseMeta(KeypointMap* map) const {
    const Entry& e = Find(kMeta, 1);
    nlohmann::json meta;
    try {
      meta =
          nlohmann::json::parse(bytes_.begin() + static_cast<std::ptrdiff_t>(e.offset),
                                bytes_.begin() + static_cast<std::ptrdiff_t>(e.offset + e.count));
      map->extractor.name = meta.at("extractor").at("name").get<std::string>();
      map->extractor.version = meta.at("extractor").at("version").get<std::string>();
      map->extractor.settings = meta.at("extractor").at("settings").get<std::string>();
      map->points_in = meta.at("points_in").get<std::uint64_t>();
      // Maps written before the builder recorded it: computed after loading.
      map->observation_rms_px = meta.value("observation_rms_px", -1.0);
      map->settings_json = meta.at("settings").dump();
      for (const nlohmann::json& im : meta.at("images")) {
        TrainingImage t;
        t.name = im.at("name").get<std::string>();
        const auto model = CameraModelFromName(im.at("model").get<std::string>());
        if (!model) Fail("metadata: unknown camera model " + im.at("model").dump());
        const auto k = im.at("intrinsics").get<std::vector<double>>();
        const auto p = im.at("cam_from_world").get<std::vector<double>>();
        if ((k.size() != 8 && k.size() != kGeneralIntrinsics) || p.size() != 7) {
          Fail("metadata: malformed training image " + t.name);
        }
        t.camera =
            CameraFromGeneralForm(*model, im.at("width").get<int>(), im.at("height").get<int>(), k);
        if (std::string problem = t.camera.Validate(); !problem.empty()) {
          Fail("metadata: training image " + t.name + ": " + problem);
        }
        t.cam_from_world.rotation = Eigen::Quaterniond(p[0], p[1], p[2], p[3]).normalized();
        t.cam_from_world.translation = {p[4], p[5], p[6]};
        map->images.push_back(std::move(t));
      }
    } catch (const nlohmann::json::exception& error) {
      Fail(fmt::format("metadata: {}", error.what()));
    }
  }

  std::string_view bytes_;
  std::string name_;
  std::vector<Entry> entries_;
};

}  // namespace

KeypointMap DeserializeMap(std::string_view bytes, const std::string& name) {
  return MapParser(bytes, name).Parse();
}

KeypointMap ReadMap(const std::filesystem::path& path) {
  return DeserializeMap(FileBytes::Read(path).view(), path.string());
}

}  // namespace sextant
