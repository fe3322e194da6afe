// PLY: the header, then an ASCII or binary little-endian vertex element. Only what point clouds
// need: x y z (float or double), nx ny nz, red green blue (uchar); other vertex properties are
// skipped by their declared size, elements after the vertices are ignored.
#include "sextant/sfm/ply.h"

#include <fmt/format.h>

#include <array>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include "binary_io.h"
#include "sextant/core/atomic_file.h"
#include "sextant/core/error.h"
#include "sextant/internal/text_parse.h"

namespace sextant {
namespace {

using internal::Fields;
using internal::LineReader;

enum class Type { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

std::optional<Type> TypeFromName(std::string_view name) {
  struct Entry {
    std::string_view name;
    Type type;
  };
  constexpr std::array<Entry, 16> kTypes = {{{"char", Type::kInt8},
                                             {"int8", Type::kInt8},
                                             {"uchar", Type::kUint8},
                                             {"uint8", Type::kUint8},
                                             {"short", Type::kInt16},
                                             {"int16", Type::kInt16},
                                             {"ushort", Type::kUint16},
                                             {"uint16", Type::kUint16},
                                             {"int", Type::kInt32},
                                             {"int32", Type::kInt32},
                                             {"uint", Type::kUint32},
                                             {"uint32", Type::kUint32},
                                             {"float", Type::kFloat32},
                                             {"float32", Type::kFloat32},
                                             {"double", Type::kFloat64},
                                             {"float64", Type::kFloat64}}};
  for (const Entry& entry : kTypes) {
    if (entry.name == name) return entry.type;
  }
  return std::nullopt;
}

std::size_t TypeSize(Type type) {
  switch (type) {
    case Type::kInt8:
    case Type::kUint8:
      return 1;
    case Type::kInt16:
    case Type::kUint16:
      return 2;
    case Type::kInt32:
    case Type::kUint32:
    case Type::kFloat32:
      return 4;
    case Type::kFloat64:
      return 8;
  }
  return 1;
}

double LoadValue(Type type, const char* p) {
  using internal::FromLittleEndian;
  switch (type) {
    case Type::kInt8:
      return FromLittleEndian<std::int8_t>(p);
    case Type::kUint8:
      return FromLittleEndian<std::uint8_t>(p);
    case Type::kInt16:
      return FromLittleEndian<std::int16_t>(p);
    case Type::kUint16:
      return FromLittleEndian<std::uint16_t>(p);
    case Type::kInt32:
      return FromLittleEndian<std::int32_t>(p);
    case Type::kUint32:
      return FromLittleEndian<std::uint32_t>(p);
    case Type::kFloat32:
      return FromLittleEndian<float>(p);
    case Type::kFloat64:
      return FromLittleEndian<double>(p);
  }
  return 0;
}

struct Property {
  std::string name;
  Type type = Type::kFloat32;
  bool is_list = false;
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Property> properties;
  std::size_t line = 0;  // of its header line, for messages
};

struct Header {
  bool binary = false;
  std::vector<Element> elements;
  std::size_t num_lines = 0;
};

Header ReadHeader(LineReader& reader) {
  Header header;
  std::string_view line;
  if (!reader.NextRaw(&line) || internal::Trim(line) != "ply") {
    reader.Fail("expected 'ply' (this is not a PLY file)");
  }
  bool has_format = false;
  for (;;) {
    if (!reader.NextRaw(&line)) reader.Fail("the file ends inside the header (no end_header)");
    Fields fields(reader, line);
    if (fields.AtEnd()) continue;
    const std::string_view keyword = fields.Token("a header keyword");
    if (keyword == "comment" || keyword == "obj_info") continue;
    if (keyword == "end_header") break;
    if (keyword == "format") {
      const std::string_view format = fields.Token("the format");
      const std::string_view version = fields.Token("the format version");
      if (format == "ascii") {
        header.binary = false;
      } else if (format == "binary_little_endian") {
        header.binary = true;
      } else {
        reader.Fail(fmt::format("unsupported format {}; expected ascii or binary_little_endian",
                                internal::Quote(format)));
      }
      if (version != "1.0") {
        reader.Fail("unsupported format version " + internal::Quote(version) + "; expected 1.0");
      }
      fields.ExpectEnd("the format");
      has_format = true;
    } else if (keyword == "element") {
      Element element;
      element.name = std::string(fields.Token("the element name"));
      element.count = fields.Integer<std::uint64_t>("the element count");
      element.line = reader.line_number();
      fields.ExpectEnd("the element count");
      header.elements.push_back(std::move(element));
    } else if (keyword == "property") {
      if (header.elements.empty()) reader.Fail("property before any element");
      Property property;
      std::string_view type_name = fields.Token("the property type");
      if (type_name == "list") {
        property.is_list = true;
        const std::string_view count_type = fields.Token("the list count type");
        if (!TypeFromName(count_type)) {
          reader.Fail("unknown property type " + internal::Quote(count_type));
        }
        type_name = fields.Token("the list item type");
      }
      const std::optional<Type> type = TypeFromName(type_name);
      if (!type) reader.Fail("unknown property type " + internal::Quote(type_name));
      property.type = *type;
      property.name = std::string(fields.Token("the property name"));
      fields.ExpectEnd("the property name");
      header.elements.back().properties.push_back(std::move(property));
    } else {
      reader.Fail("unknown header keyword " + internal::Quote(keyword));
    }
  }
  if (!has_format) reader.Fail("the header has no format line");
  header.num_lines = reader.line_number();
  return header;
}

// Where each wanted property sits in a vertex, resolved from the header.
struct VertexLayout {
  std::size_t num_properties = 0;
  std::size_t stride = 0;  // bytes per vertex in binary
  std::vector<Type> types;
  std::vector<std::size_t> offsets;
  std::array<std::size_t, 3> position{}, normal{}, color{};
  bool has_normals = false, has_colors = false;
};

// Index of property `name`, or nullopt.
std::optional<std::size_t> FindProperty(const Element& vertex, std::string_view name) {
  for (std::size_t i = 0; i < vertex.properties.size(); ++i) {
    if (vertex.properties[i].name == name) return i;
  }
  return std::nullopt;
}

VertexLayout MakeLayout(const Element& vertex, const std::string& name) {
  VertexLayout layout;
  for (const Property& p : vertex.properties) {
    if (p.is_list) {
      ThrowInputError(
          name, vertex.line,
          fmt::format("vertex property '{}' is a list; expected scalar properties", p.name));
    }
    layout.types.push_back(p.type);
    layout.offsets.push_back(layout.stride);
    layout.stride += TypeSize(p.type);
  }
  layout.num_properties = vertex.properties.size();

  // All three of a group or none of it; position is required, in float or double.
  auto group = [&](const std::array<const char*, 3>& names, std::array<std::size_t, 3>* out,
                   bool required, bool want_uchar) {
    int found = 0;
    for (std::size_t k = 0; k < 3; ++k) {
      if (const auto index = FindProperty(vertex, names[k])) {
        (*out)[k] = *index;
        ++found;
      }
    }
    if (found == 0 && !required) return false;
    for (std::size_t k = 0; k < 3; ++k) {
      const auto index = FindProperty(vertex, names[k]);
      if (!index) {
        ThrowInputError(name, vertex.line,
                        fmt::format("the vertex element has no property '{}'; expected {} {} {}",
                                    names[k], names[0], names[1], names[2]));
      }
      const Type type = vertex.properties[*index].type;
      const bool ok =
          want_uchar ? type == Type::kUint8 : (type == Type::kFloat32 || type == Type::kFloat64);
      if (!ok) {
        ThrowInputError(name, vertex.line,
                        fmt::format("vertex property '{}' must be {}", names[k],
                                    want_uchar ? "uchar" : "float or double"));
      }
    }
    return true;
  };
  group({"x", "y", "z"}, &layout.position, true, false);
  layout.has_normals = group({"nx", "ny", "nz"}, &layout.normal, false, false);
  layout.has_colors = group({"red", "green", "blue"}, &layout.color, false, true);
  return layout;
}

void Reserve(PointCloud* cloud, const VertexLayout& layout, std::uint64_t count) {
  cloud->positions.reserve(count);
  if (layout.has_normals) cloud->normals.reserve(count);
  if (layout.has_colors) cloud->colors.reserve(count);
}

// Appends one vertex from its property values; false when a used value is not finite.
bool AddVertex(const std::vector<double>& values, const VertexLayout& layout, PointCloud* cloud) {
  const auto& p = layout.position;
  const Eigen::Vector3d position(values[p[0]], values[p[1]], values[p[2]]);
  if (!position.allFinite()) return false;
  cloud->positions.push_back(position);
  if (layout.has_normals) {
    const auto& n = layout.normal;
    const Eigen::Vector3d normal(values[n[0]], values[n[1]], values[n[2]]);
    if (!normal.allFinite()) return false;
    cloud->normals.push_back(normal);
  }
  if (layout.has_colors) {
    const auto& c = layout.color;
    cloud->colors.emplace_back(static_cast<std::uint8_t>(values[c[0]]),
                               static_cast<std::uint8_t>(values[c[1]]),
                               static_cast<std::uint8_t>(values[c[2]]));
  }
  return true;
}

// Bytes from the stream's position to its end; nullopt when it cannot seek.
std::optional<std::uint64_t> BytesLeft(std::istream& in) {
  const std::istream::pos_type here = in.tellg();
  if (here == std::istream::pos_type(-1) || !in.seekg(0, std::ios::end)) {
    in.clear();
    return std::nullopt;
  }
  const std::istream::pos_type end = in.tellg();
  in.seekg(here);
  if (end == std::istream::pos_type(-1) || !in) return std::nullopt;
  return static_cast<std::uint64_t>(end - here);
}

void ReadAsciiVertices(LineReader& reader, const Element& vertex, const VertexLayout& layout,
                       std::optional<std::uint64_t> bytes_left, PointCloud* cloud) {
  // Every value takes at least two bytes ("0 "), which bounds a believable count.
  if (bytes_left && layout.num_properties > 0 &&
      vertex.count > *bytes_left / (2 * layout.num_properties) + 1) {
    ThrowInputError(reader.name(), vertex.line,
                    fmt::format("the header declares {} vertices, more than the {} bytes after "
                                "it can hold",
                                vertex.count, *bytes_left));
  }
  Reserve(cloud, layout, vertex.count);
  std::vector<double> values(layout.num_properties);
  std::string_view line;
  for (std::uint64_t i = 0; i < vertex.count; ++i) {
    if (!reader.NextRaw(&line)) {
      reader.Fail(fmt::format("the file ends after {} of the {} vertices", i, vertex.count));
    }
    Fields fields(reader, line);
    if (fields.Remaining() != layout.num_properties) {
      reader.Fail(fmt::format("expected {} values for vertex {}, got {}", layout.num_properties, i,
                              fields.Remaining()));
    }
    for (std::size_t k = 0; k < layout.num_properties; ++k) {
      values[k] = fields.Double(vertex.properties[k].name);
    }
    if (layout.has_colors) {
      for (std::size_t c : layout.color) {
        if (values[c] < 0 || values[c] > 255 || values[c] != static_cast<int>(values[c])) {
          reader.Fail(fmt::format("expected an integer 0-255 for '{}' of vertex {}",
                                  vertex.properties[c].name, i));
        }
      }
    }
    AddVertex(values, layout, cloud);
  }
}

void ReadBinaryVertices(std::istream& in, const std::string& name,
                        const std::vector<Element>& elements, std::size_t vertex_index,
                        const VertexLayout& layout, PointCloud* cloud) {
  internal::BinaryReader reader(in, name);
  // Elements before the vertices are skipped when their size is fixed.
  for (std::size_t e = 0; e < vertex_index; ++e) {
    std::uint64_t stride = 0;
    for (const Property& p : elements[e].properties) {
      if (p.is_list) {
        ThrowInputError(name, elements[e].line,
                        fmt::format("cannot skip element '{}' with list properties before the "
                                    "vertices",
                                    elements[e].name));
      }
      stride += TypeSize(p.type);
    }
    if (stride > 0 && elements[e].count > reader.remaining() / stride) {
      reader.Fail(reader.offset(),
                  fmt::format("element '{}' needs more bytes than are left", elements[e].name));
    }
    std::vector<char> skip(1 << 16);
    std::uint64_t left = elements[e].count * stride;
    while (left > 0) {
      const std::uint64_t n = std::min<std::uint64_t>(left, skip.size());
      reader.ReadBytes(skip.data(), n, "element " + elements[e].name);
      left -= n;
    }
  }
  const Element& vertex = elements[vertex_index];
  if (layout.stride == 0 || vertex.count > reader.remaining() / layout.stride) {
    reader.Fail(reader.offset(),
                fmt::format("the header declares {} vertices of {} bytes, but only {} bytes "
                            "follow (truncated file?)",
                            vertex.count, layout.stride, reader.remaining()));
  }
  Reserve(cloud, layout, vertex.count);
  std::vector<char> bytes(layout.stride);
  std::vector<double> values(layout.num_properties);
  for (std::uint64_t i = 0; i < vertex.count; ++i) {
    const std::uint64_t at = reader.offset();
    reader.ReadBytes(bytes.data(), bytes.size(), "a vertex");
    for (std::size_t k = 0; k < layout.num_properties; ++k) {
      values[k] = LoadValue(layout.types[k], bytes.data() + layout.offsets[k]);
    }
    if (!AddVertex(values, layout, cloud)) {
      reader.Fail(at, fmt::format("vertex {} has a value that is not finite", i));
    }
  }
}

}  // namespace

PointCloud ReadPly(std::istream& in, const std::string& name) {
  LineReader reader(in, name);
  const Header header = ReadHeader(reader);
  std::optional<std::size_t> vertex_index;
  for (std::size_t e = 0; e < header.elements.size(); ++e) {
    if (header.elements[e].name == "vertex") {
      vertex_index = e;
      break;
    }
  }
  if (!vertex_index) ThrowInputError(name, header.num_lines, "the header has no vertex element");
  const Element& vertex = header.elements[*vertex_index];
  const VertexLayout layout = MakeLayout(vertex, name);

  PointCloud cloud;
  if (header.binary) {
    ReadBinaryVertices(in, name, header.elements, *vertex_index, layout, &cloud);
    return cloud;
  }
  // ASCII: elements before the vertices take one line per item.
  std::string_view line;
  for (std::size_t e = 0; e < *vertex_index; ++e) {
    for (std::uint64_t i = 0; i < header.elements[e].count; ++i) {
      if (!reader.NextRaw(&line)) {
        reader.Fail(fmt::format("the file ends inside element '{}'", header.elements[e].name));
      }
    }
  }
  ReadAsciiVertices(reader, vertex, layout, BytesLeft(in), &cloud);
  return cloud;
}

PointCloud ReadPly(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) ThrowInputError(path, "cannot open for reading");
  return ReadPly(in, path.string());
}

void WritePly(const PointCloud& cloud, const std::filesystem::path& path) {
  const std::size_t n = cloud.positions.size();
  const bool normals = !cloud.normals.empty();
  const bool colors = !cloud.colors.empty();
  if ((normals && cloud.normals.size() != n) || (colors && cloud.colors.size() != n)) {
    throw InputError(fmt::format("WritePly {}: {} positions but {} normals and {} colors",
                                 path.string(), n, cloud.normals.size(), cloud.colors.size()));
  }
  WriteFileAtomically(path, [&](std::ostream& out) {
    out << "ply\nformat binary_little_endian 1.0\ncomment written by Sextant\n"
        << "element vertex " << n << "\n"
        << "property double x\nproperty double y\nproperty double z\n";
    if (normals) out << "property double nx\nproperty double ny\nproperty double nz\n";
    if (colors) out << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
    out << "end_header\n";
    for (std::size_t i = 0; i < n; ++i) {
      for (int k = 0; k < 3; ++k) internal::WriteLittleEndian<double>(out, cloud.positions[i][k]);
      if (normals) {
        for (int k = 0; k < 3; ++k) internal::WriteLittleEndian<double>(out, cloud.normals[i][k]);
      }
      if (colors) {
        for (int k = 0; k < 3; ++k)
          internal::WriteLittleEndian<std::uint8_t>(out, cloud.colors[i][k]);
      }
    }
  });
}

void ReplacePointsWithCloud(const PointCloud& cloud, Reconstruction* rec) {
  const std::size_t n = cloud.positions.size();
  if ((!cloud.normals.empty() && cloud.normals.size() != n) ||
      (!cloud.colors.empty() && cloud.colors.size() != n)) {
    throw InputError(fmt::format("point cloud: {} positions but {} normals and {} colors", n,
                                 cloud.normals.size(), cloud.colors.size()));
  }
  std::vector<Eigen::Vector3d> normals;
  normals.reserve(cloud.normals.size());
  for (std::size_t i = 0; i < cloud.normals.size(); ++i) {
    const double norm = cloud.normals[i].norm();
    if (!(norm > 1e-12) || !std::isfinite(norm)) {
      throw InputError(fmt::format("point cloud: the normal of point {} has no direction", i));
    }
    normals.push_back(cloud.normals[i] / norm);
  }

  rec->points.clear();
  rec->points.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    Point3D point;
    point.id = i + 1;
    point.xyz = cloud.positions[i];
    if (!cloud.colors.empty()) point.rgb = cloud.colors[i];
    rec->points.push_back(std::move(point));
  }
  // The old points are gone: no 2D point may refer to them any more.
  for (auto& [id, image] : rec->images) {
    for (Point2D& p : image.points2d) p.point3d_id = -1;
  }
  rec->normals = std::move(normals);
  rec->normal_source = rec->normals.empty() ? NormalSource::kNone : NormalSource::kInput;
}

}  // namespace sextant
