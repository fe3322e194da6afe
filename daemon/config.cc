#include "config.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <initializer_list>
#include <regex>
#include <set>
#include <sstream>
#include <thread>

#include "sextant/core/error.h"
#include "sextant/core/intrinsics.h"
#include "sextant/dds/discovery.h"
#include "sextant/dds/topics.h"
#include "sextant/image/image_files.h"
#include "sextant/image/opencv_codecs.h"
#include "sextant/localize/frame_camera.h"

namespace sextant::daemon {
namespace {

// Walks the YAML tree with the dotted path of each field, so every error says where it is.
class Reader {
 public:
  explicit Reader(std::filesystem::path file) : file_(std::move(file)) {}

  [[noreturn]] void Fail(const YAML::Node& node, const std::string& field,
                         const std::string& problem) const {
    const YAML::Mark mark = node.Mark();
    const std::size_t line = mark.line >= 0 ? static_cast<std::size_t>(mark.line) + 1 : 0;
    if (line == 0) ThrowInputError(file_, field + ": " + problem);
    ThrowInputError(file_, line, field + ": " + problem);
  }

  // Every key of `map` must be one of `known`.
  void Keys(const YAML::Node& map, const std::string& path,
            std::initializer_list<const char*> known) const {
    if (!map.IsMap()) Fail(map, path.empty() ? "(top level)" : path, "expected a mapping");
    const std::set<std::string> names(known.begin(), known.end());
    std::set<std::string> seen;
    for (const auto& item : map) {
      if (!item.first.IsScalar()) {
        Fail(item.first, path.empty() ? "(top level)" : path, "a key must be plain text");
      }
      const std::string key = item.first.Scalar();
      // YAML parsers keep one of two equal keys silently; a second section would be ignored.
      if (!seen.insert(key).second) Fail(item.first, Join(path, key), "duplicate key");
      if (!names.count(key)) {
        std::string list;
        for (const char* k : known) list += (list.empty() ? "" : ", ") + std::string(k);
        Fail(item.first, Join(path, key), "unknown key (expected one of: " + list + ")");
      }
    }
  }

  YAML::Node Section(const YAML::Node& map, const char* key, const std::string& path) const {
    const YAML::Node node = map[key];
    if (node && !node.IsNull() && !node.IsMap()) Fail(node, Join(path, key), "expected a mapping");
    return node;
  }

  void Get(const YAML::Node& map, const char* key, const std::string& path,
           std::string* out) const {
    const YAML::Node node = map[key];
    if (!node) return;
    if (node.IsNull()) {
      out->clear();
      return;
    }
    if (!node.IsScalar()) Fail(node, Join(path, key), "expected a text value");
    *out = node.Scalar();
  }
  void Get(const YAML::Node& map, const char* key, const std::string& path,
           std::filesystem::path* out) const {
    std::string text = out->string();
    Get(map, key, path, &text);
    *out = text;
  }
  void Get(const YAML::Node& map, const char* key, const std::string& path, bool* out) const {
    const YAML::Node node = map[key];
    if (!node) return;
    const std::string text = node.IsScalar() ? node.Scalar() : "";
    if (text == "true") {
      *out = true;
    } else if (text == "false") {
      *out = false;
    } else {
      Fail(node, Join(path, key), fmt::format("expected true or false, got '{}'", text));
    }
  }
  void Get(const YAML::Node& map, const char* key, const std::string& path, int* out) const {
    const YAML::Node node = map[key];
    if (!node) return;
    const std::string text = node.IsScalar() ? node.Scalar() : "";
    int value = 0;
    const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (text.empty() || error != std::errc() || end != text.data() + text.size()) {
      Fail(node, Join(path, key), fmt::format("expected an integer, got '{}'", text));
    }
    *out = value;
  }
  void Get(const YAML::Node& map, const char* key, const std::string& path, double* out) const {
    const YAML::Node node = map[key];
    if (!node) return;
    const std::string text = node.IsScalar() ? node.Scalar() : "";
    double value = 0;
    const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (text.empty() || error != std::errc() || end != text.data() + text.size() ||
        !std::isfinite(value)) {
      Fail(node, Join(path, key), fmt::format("expected a number, got '{}'", text));
    }
    *out = value;
  }
  template <typename Enum>
  void Choice(const YAML::Node& map, const char* key, const std::string& path, Enum* out,
              std::initializer_list<std::pair<const char*, Enum>> choices) const {
    const YAML::Node node = map[key];
    if (!node) return;
    const std::string text = node.IsScalar() ? node.Scalar() : "";
    std::string list;
    for (const auto& [name, value] : choices) {
      if (text == name) {
        *out = value;
        return;
      }
      list += (list.empty() ? "" : ", ") + std::string(name);
    }
    Fail(node, Join(path, key), fmt::format("'{}' is not one of: {}", text, list));
  }

  // Runs a component's Check() and reports its message at the section's line.
  template <typename Check>
  void Checked(const YAML::Node& node, const std::string& path, Check check) const {
    try {
      check();
    } catch (const InputError& e) {
      if (node) Fail(node, path, e.what());
      ThrowInputError(file_, e.what());
    }
  }

  static std::string Join(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
  }

 private:
  std::filesystem::path file_;
};

void ReadV4l2(const Reader& r, const YAML::Node& node, const std::string& path, V4l2Options* v) {
  r.Keys(
      node, path,
      {"device", "width", "height", "fps", "format", "buffers", "reopen_min_ms", "reopen_max_ms"});
  r.Get(node, "device", path, &v->device);
  r.Get(node, "width", path, &v->width);
  r.Get(node, "height", path, &v->height);
  r.Get(node, "fps", path, &v->fps);
  if (const YAML::Node f = node["format"]) {
    if (!f.IsScalar() || !ParseV4l2PixelFormat(f.Scalar(), &v->format)) {
      r.Fail(f, path + ".format", "expected auto, GREY, YUYV or MJPEG");
    }
  }
  r.Get(node, "buffers", path, &v->buffers);
  r.Get(node, "reopen_min_ms", path, &v->reopen_min_ms);
  r.Get(node, "reopen_max_ms", path, &v->reopen_max_ms);
}

void ReadReplay(const Reader& r, const YAML::Node& node, const std::string& path, CameraConfig* c) {
  r.Keys(node, path, {"path", "pacing", "fps", "loop", "preload", "drop_late", "exit_at_end"});
  r.Get(node, "path", path, &c->replay.path);
  r.Choice(node, "pacing", path, &c->replay.pacing,
           {{ReplayPacingName(ReplayPacing::kRecorded), ReplayPacing::kRecorded},
            {ReplayPacingName(ReplayPacing::kFixedRate), ReplayPacing::kFixedRate},
            {ReplayPacingName(ReplayPacing::kAsFastAsPossible), ReplayPacing::kAsFastAsPossible}});
  r.Get(node, "fps", path, &c->replay.fps);
  r.Get(node, "loop", path, &c->replay.loop);
  r.Get(node, "preload", path, &c->replay.preload);
  r.Get(node, "drop_late", path, &c->replay.drop_late);
  r.Get(node, "exit_at_end", path, &c->exit_at_end);
  // Checked here (with the section's line) only when it is the source in use.
  if (c->source == SourceType::kReplay && !c->replay.path.empty()) {
    r.Checked(node, path, [&] { c->replay.Check(); });
  }
}

// source: its type and the sections of both kinds (only the one in use is checked).
void ReadSource(const Reader& r, const YAML::Node& s, const std::string& path, CameraConfig* c) {
  r.Keys(s, path, {"type", "v4l2", "replay"});
  r.Choice(s, "type", path, &c->source,
           {{"v4l2", SourceType::kV4l2}, {"replay", SourceType::kReplay}});
  if (const YAML::Node v = r.Section(s, "v4l2", path); v) {
    ReadV4l2(r, v, path + ".v4l2", &c->v4l2);
    if (c->source == SourceType::kV4l2) r.Checked(v, path + ".v4l2", [&] { c->v4l2.Check(); });
  }
  if (const YAML::Node p = r.Section(s, "replay", path); p) {
    ReadReplay(r, p, path + ".replay", c);
  }
}

void ReadLocalizer(const Reader& r, const YAML::Node& root, LocalizerOptions* l, bool* from_map,
                   bool* first_octave_given) {
  if (const YAML::Node e = r.Section(root, "extractor", ""); e) {
    r.Keys(e, "extractor",
           {"implementation", "max_features", "num_octave_layers", "contrast_threshold",
            "edge_threshold", "sigma", "normalization", "first_octave"});
    std::string implementation = "map";
    r.Get(e, "implementation", "extractor", &implementation);
    *from_map = implementation == "map";
    if (!*from_map) l->extractor.implementation = implementation;
    r.Get(e, "max_features", "extractor", &l->extractor.max_features);
    r.Get(e, "num_octave_layers", "extractor", &l->extractor.num_octave_layers);
    r.Get(e, "contrast_threshold", "extractor", &l->extractor.contrast_threshold);
    r.Get(e, "edge_threshold", "extractor", &l->extractor.edge_threshold);
    r.Get(e, "sigma", "extractor", &l->extractor.sigma);
    r.Get(e, "first_octave", "extractor", &l->extractor.sextant_sift.first_octave);
    *first_octave_given = static_cast<bool>(e["first_octave"]);
    r.Choice(e, "normalization", "extractor", &l->extractor.normalization,
             {{"sift", DescriptorNormalization::kSift},
              {"rootsift", DescriptorNormalization::kRootSift}});
    if (!*from_map) r.Checked(e, "extractor", [&] { l->extractor.Check(); });
  }
  if (const YAML::Node m = r.Section(root, "matcher", ""); m) {
    r.Keys(m, "matcher",
           {"index", "ratio", "mutual", "guided_window_px", "guided_ratio", "guided_max_keypoints",
            "guided_scale_factor", "guided_views_per_keypoint", "kd_trees", "kd_checks"});
    r.Choice(m, "index", "matcher", &l->matcher.index,
             {{"auto", MatcherIndex::kAuto},
              {"exact", MatcherIndex::kExact},
              {"kdtree", MatcherIndex::kKdTree}});
    r.Get(m, "ratio", "matcher", &l->matcher.ratio);
    r.Get(m, "mutual", "matcher", &l->matcher.mutual);
    r.Get(m, "guided_window_px", "matcher", &l->matcher.guided_window_px);
    r.Get(m, "guided_ratio", "matcher", &l->matcher.guided_ratio);
    r.Get(m, "guided_scale_factor", "matcher", &l->matcher.guided_scale_factor);
    r.Get(m, "guided_views_per_keypoint", "matcher", &l->matcher.guided_views_per_keypoint);
    r.Get(m, "kd_trees", "matcher", &l->matcher.kd_trees);
    r.Get(m, "kd_checks", "matcher", &l->matcher.kd_checks);
    int guided_max = static_cast<int>(l->matcher.guided_max_keypoints);
    r.Get(m, "guided_max_keypoints", "matcher", &guided_max);
    if (guided_max < 0) {
      r.Fail(m["guided_max_keypoints"], "matcher.guided_max_keypoints",
             fmt::format("must be >= 0, got {}", guided_max));
    }
    l->matcher.guided_max_keypoints = static_cast<std::size_t>(guided_max);
    r.Checked(m, "matcher", [&] { l->matcher.Check(); });
  }
  if (const YAML::Node p = r.Section(root, "pose", ""); p) {
    r.Keys(p, "pose",
           {"max_error_px", "confidence", "min_iterations", "max_iterations", "robust_scale_px",
            "refinement_iterations", "min_inliers_ok", "min_inliers_weak", "max_rms_ok_px",
            "rms_ok_per_map_error", "guided_min_inlier_ratio"});
    r.Get(p, "max_error_px", "pose", &l->pose.max_error_px);
    r.Get(p, "confidence", "pose", &l->pose.confidence);
    r.Get(p, "min_iterations", "pose", &l->pose.min_iterations);
    r.Get(p, "max_iterations", "pose", &l->pose.max_iterations);
    r.Get(p, "robust_scale_px", "pose", &l->pose.robust_scale_px);
    r.Get(p, "refinement_iterations", "pose", &l->pose.refinement_iterations);
    r.Get(p, "min_inliers_ok", "pose", &l->pose.min_inliers_ok);
    r.Get(p, "min_inliers_weak", "pose", &l->pose.min_inliers_weak);
    r.Get(p, "max_rms_ok_px", "pose", &l->pose.max_rms_ok_px);
    r.Get(p, "rms_ok_per_map_error", "pose", &l->pose.rms_ok_per_map_error);
    r.Get(p, "guided_min_inlier_ratio", "pose", &l->pose.guided_min_inlier_ratio);
    r.Checked(p, "pose", [&] { l->pose.Check(); });
  }
}

void CheckStopTimeout(int ms) {
  if (ms < 100 || ms > 600000)
    throw InputError("pipeline.stop_timeout_ms must be in [100, 600000]");
}

const std::regex& RosName() {
  static const std::regex name("[A-Za-z][A-Za-z0-9_]*");
  return name;
}

// Core's intrinsics errors begin "intrinsics: ", which is the field's own name here.
template <typename Build>
void Checked(const Reader& r, const YAML::Node& n, const std::string& field, Build build) {
  try {
    build();
  } catch (const InputError& e) {
    std::string message = e.what();
    if (message.rfind("intrinsics: ", 0) == 0) message.erase(0, 12);
    r.Fail(n, field, message);
  }
}

// intrinsics: either `sextant calibrate`'s one-line text ("fisheye:fx,fy,...") or a mapping of
// named fields with an optional model; fx 0 (or no section) means the map's camera. `field`
// names it ("intrinsics", "cameras[1].intrinsics").
void ReadIntrinsics(const Reader& r, const YAML::Node& n, const std::string& field,
                    std::optional<Camera>* out) {
  if (!n || n.IsNull()) return;
  if (n.IsScalar()) {
    Checked(r, n, field, [&] { *out = ParseIntrinsics(n.Scalar()); });
    return;
  }
  static const std::vector<std::string> kFields = {"fx", "fy", "cx", "cy", "k1", "k2",  "p1",
                                                   "p2", "k3", "k4", "k5", "k6", "sx1", "sy1"};
  r.Keys(n, field,
         {"model", "fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6", "sx1",
          "sy1"});
  std::optional<CameraModel> model;
  if (const YAML::Node m = n["model"]; m) {
    std::string name;
    r.Get(n, "model", field, &name);
    model = CameraModelFromName(name);
    if (!model) r.Fail(m, field + ".model", UnsupportedCameraModelText(name));
  }
  std::map<std::string, double> fields;
  for (const std::string& key : kFields) {
    if (!n[key]) continue;
    double value = 0;
    r.Get(n, key.c_str(), field, &value);
    fields[key] = value;
  }
  const double fx = fields.count("fx") ? fields["fx"] : 0;
  if (fx < 0 || (fields.count("fy") && fields["fy"] < 0)) {
    r.Fail(n, field, "fx and fy must be >= 0 (0: the map's)");
  }
  if (fx > 0) Checked(r, n, field, [&] { *out = CameraFromFields(model, fields); });
}

// dds.discovery_server: "host:port;host:port" or a list of "host:port" (position = server id, ""
// keeps an id unused), kept as ROS_DISCOVERY_SERVER's text; each entry must give its port.
void ReadDiscoveryServer(const Reader& r, const YAML::Node& dds, std::string* out) {
  const YAML::Node node = dds["discovery_server"];
  if (!node || node.IsNull()) return;
  const char* field = "dds.discovery_server";
  if (node.IsSequence()) {
    out->clear();
    for (std::size_t i = 0; i < node.size(); ++i) {
      if (!node[i].IsScalar() || node[i].Scalar().find(';') != std::string::npos) {
        r.Fail(node[i], fmt::format("{}[{}]", field, i), "expected one \"host:port\"");
      }
      *out += (i == 0 ? "" : ";") + node[i].Scalar();
    }
  } else if (node.IsScalar()) {
    *out = node.Scalar();
  } else {
    r.Fail(node, field, "expected \"host:port\" or a list of them");
  }
  if (out->empty()) return;  // none: ROS_DISCOVERY_SERVER, else multicast
  try {
    dds::ParseDiscoveryServers(*out, "", /*require_port=*/true);
  } catch (const InputError& e) {
    r.Fail(node, field, std::string(e.what()).substr(2));  // without the empty field's ": "
  }
}

// Runs a component's Check(); its message names the component's own field, this adds the
// config section it is in ("pipeline." + "queue_capacity ...").
template <typename Check>
void CheckSection(const std::string& section, Check check) {
  try {
    check();
  } catch (const InputError& e) {
    throw InputError(section + "." + e.what());
  }
}

// One camera's fields; errors carry its place in the file ("cameras[1]." or none).
void CheckCamera(const DaemonConfig& config, const CameraConfig& camera) {
  const std::string& at = camera.field;
  // The rule of the topics it names (dds/topics.h), so that a name this accepts is one the
  // publisher takes.
  if (!dds::IsValidCameraName(camera.name)) {
    throw InputError(fmt::format(
        "{}: '{}' is not a camera name ([A-Za-z][A-Za-z0-9_]*, at most {} characters, not 'all')",
        at.empty() ? "camera_name" : at + "name", camera.name, dds::kMaxCameraNameLength));
  }
  if (camera.source == SourceType::kReplay) {
    if (camera.replay.path.empty()) {
      throw InputError(at + "source.replay.path: no replay path given");
    }
    CheckSection(at + "source.replay", [&] { camera.replay.Check(); });
  } else {
    CheckSection(at + "source.v4l2", [&] { camera.v4l2.Check(); });
  }
  if (camera.intrinsics && !(camera.intrinsics->fy > 0)) {
    throw InputError(at + "intrinsics.fy must be > 0 when fx is given");
  }
  // The frames' own checks and how they relate (the publisher names its fields tf.*).
  dds::PublisherOptions frames = PublisherOptionsFor(config, camera);
  frames.profiles.clear();  // checked when the daemon opens it, with its path
  frames.allow_lan = false;
  try {
    frames.Check();
  } catch (const InputError& e) {
    throw InputError(at + e.what());
  }
}

}  // namespace

void DaemonConfig::Check() const {
  if (map.empty()) throw InputError("map: no map file given");
  localizer.Check();  // names its own sections: extractor, matcher, pose
  CheckSection("tracking", [&] { tracking.Check(); });
  CheckSection("pipeline", [&] { pipeline.Check(); });
  if (dds.domain < 0 || dds.domain > 232) throw InputError("dds.domain must be in [0, 232]");
  if (dds.deadline_ms < 0 || dds.deadline_ms > 60000) {
    throw InputError("dds.deadline_ms must be in [0, 60000]");
  }
  if (dds.wait_for_readers < 0 || dds.wait_for_readers > 1000) {
    throw InputError("dds.wait_for_readers must be in [0, 1000]");
  }
  if (!(dds.wait_for_readers_s >= 0 && dds.wait_for_readers_s <= 3600)) {
    throw InputError("dds.wait_for_readers_s must be in [0, 3600]");
  }
  if (!std::regex_match(dds.frame_id, RosName())) {
    throw InputError(fmt::format("tf.map_frame: '{}' is not a ROS name", dds.frame_id));
  }
  // The servers (or ROS_DISCOVERY_SERVER's); the built-in settings reach only loopback ones.
  const dds::DiscoveryChoice discovery =
      dds::ChooseDiscovery(dds.discovery_server, "dds.discovery_server");
  if (dds.profiles.empty() && !dds.allow_lan) dds::CheckServersOnLoopback(discovery);
  if (cameras.empty()) throw InputError("cameras: no camera given");
  std::set<std::string> names, frames;
  for (const CameraConfig& camera : cameras) {
    CheckCamera(*this, camera);
    if (!names.insert(camera.name).second) {
      throw InputError(
          fmt::format("{}name: '{}' is the name of another camera too", camera.field, camera.name));
    }
    const std::string frame = PublisherOptionsFor(*this, camera).tf.CameraFrame(camera.name);
    if (!frames.insert(frame).second) {
      throw InputError(
          fmt::format("{}camera_frame: '{}' is another camera's frame too", camera.field, frame));
    }
  }
  if (rig) {
    rig->Check();
    if (dds.tf.base_frame.empty()) {
      throw InputError("rig: needs tf.base_frame, the body's frame (e.g. base_link)");
    }
    if (cameras.size() > kMaxRigCameras) {
      throw InputError(fmt::format("rig: at most {} cameras", kMaxRigCameras));
    }
    if (names.count(rig->name) > 0) {
      throw InputError(fmt::format("rig.name: '{}' is a camera's name too", rig->name));
    }
    dds::PublisherOptions body = RigPublisherOptions(*this);
    body.profiles.clear();
    body.allow_lan = false;
    CheckSection("rig", [&] { body.Check(); });
  }
  CheckStopTimeout(stop_timeout_ms);
  if (status_period_ms < 50 || status_period_ms > 60000) {
    throw InputError("status.period_ms must be in [50, 60000]");
  }
  static const std::set<std::string> levels = {"trace", "debug", "info", "warn", "error", "off"};
  if (!levels.count(log_level)) {
    throw InputError(fmt::format(
        "log.level: '{}' is not one of trace, debug, info, warn, error, off", log_level));
  }
}

namespace {

// camera_in_base: where the camera sits on the body, as a translation and a unit quaternion.
void ReadMounting(const Reader& r, const YAML::Node& m, const std::string& path, Rigid3* pose) {
  r.Keys(m, path, {"x", "y", "z", "qx", "qy", "qz", "qw"});
  double q[4] = {pose->rotation.x(), pose->rotation.y(), pose->rotation.z(), pose->rotation.w()};
  r.Get(m, "x", path, &pose->translation.x());
  r.Get(m, "y", path, &pose->translation.y());
  r.Get(m, "z", path, &pose->translation.z());
  r.Get(m, "qx", path, &q[0]);
  r.Get(m, "qy", path, &q[1]);
  r.Get(m, "qz", path, &q[2]);
  r.Get(m, "qw", path, &q[3]);
  const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  // Four printed decimals are a unit quaternion to about 1e-4: normalize those, refuse the rest.
  if (std::abs(norm - 1) > 1e-3) {
    r.Fail(m, path,
           fmt::format("(qx, qy, qz, qw) must be a unit quaternion, its norm is {:.6f}", norm));
  }
  pose->rotation = Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized();
}

// tf: the frames shared by every camera, and with a single camera its frame and mounting
// (with `cameras:` each entry has its own).
void ReadTf(const Reader& r, const YAML::Node& t, bool camera_list, DaemonConfig* c) {
  r.Keys(t, "tf",
         {"publish", "map_frame", "camera_frame", "odom_frame", "base_frame", "camera_in_base",
          "max_odom_age_s"});
  dds::PublisherOptions* o = &c->dds;
  r.Get(t, "publish", "tf", &o->tf.publish);
  r.Get(t, "map_frame", "tf", &o->frame_id);
  r.Get(t, "odom_frame", "tf", &o->tf.odom_frame);
  r.Get(t, "base_frame", "tf", &o->tf.base_frame);
  r.Get(t, "max_odom_age_s", "tf", &o->tf.max_odom_age_s);
  for (const char* key : {"camera_frame", "camera_in_base"}) {
    if (camera_list && t[key]) {
      r.Fail(t[key], std::string("tf.") + key,
             "with a cameras: list, each camera has its own (cameras[i]." + std::string(key) + ")");
    }
  }
  CameraConfig& only = c->cameras.front();
  r.Get(t, "camera_frame", "tf", &only.camera_frame);
  if (const YAML::Node m = r.Section(t, "camera_in_base", "tf"); m) {
    ReadMounting(r, m, "tf.camera_in_base", &only.base_from_camera);
  }
  r.Checked(t, "tf", [&] { o->tf.Check(); });
}

// dds.security: what is given here wins over the ROS_SECURITY_* variables.
void ReadSecurity(const Reader& r, const YAML::Node& s, security::SecurityOptions* out) {
  const std::string path = "dds.security";
  r.Keys(s, path, {"enable", "strategy", "keystore", "enclave"});
  if (s["enable"]) {
    bool enable = false;
    r.Get(s, "enable", path, &enable);
    out->enable = enable;
  }
  if (s["strategy"]) {
    security::Strategy strategy = security::Strategy::kEnforce;
    r.Choice(s, "strategy", path, &strategy,
             {{"Enforce", security::Strategy::kEnforce},
              {"Permissive", security::Strategy::kPermissive}});
    out->strategy = strategy;
  }
  if (s["keystore"]) {
    std::filesystem::path keystore;
    r.Get(s, "keystore", path, &keystore);
    out->keystore = keystore;
  }
  if (s["enclave"]) {
    std::string enclave;
    r.Get(s, "enclave", path, &enclave);
    out->enclave = enclave;
  }
}

// cameras: a list of entries, each with a name, a source, intrinsics, a camera frame and its
// mounting; what is not given is the single camera's default.
void ReadCameras(const Reader& r, const YAML::Node& list, DaemonConfig* c) {
  if (!list.IsSequence() || list.size() == 0) {
    r.Fail(list, "cameras", "expected a list of cameras (- name: ..., source: ...)");
  }
  c->cameras.clear();
  for (std::size_t i = 0; i < list.size(); ++i) {
    const YAML::Node entry = list[i];
    const std::string path = fmt::format("cameras[{}]", i);
    r.Keys(entry, path, {"name", "source", "intrinsics", "camera_frame", "camera_in_base"});
    CameraConfig camera;
    camera.field = path + ".";
    if (!entry["name"]) r.Fail(entry, path + ".name", "every camera needs a name");
    r.Get(entry, "name", path, &camera.name);
    if (const YAML::Node s = r.Section(entry, "source", path); s) {
      ReadSource(r, s, path + ".source", &camera);
    }
    ReadIntrinsics(r, entry["intrinsics"], path + ".intrinsics", &camera.intrinsics);
    r.Get(entry, "camera_frame", path, &camera.camera_frame);
    if (const YAML::Node m = r.Section(entry, "camera_in_base", path); m) {
      ReadMounting(r, m, path + ".camera_in_base", &camera.base_from_camera);
    }
    c->cameras.push_back(std::move(camera));
  }
}

}  // namespace

DaemonConfig LoadConfig(const std::filesystem::path& file) {
  std::error_code error;
  if (!std::filesystem::is_regular_file(file, error)) ThrowInputError(file, "no such file");
  std::ifstream in(file, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  if (!in) ThrowInputError(file, "cannot read");
  return ParseConfig(text.str(), file);
}

DaemonConfig ParseConfig(const std::string& text, const std::filesystem::path& file) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    ThrowInputError(file, static_cast<std::size_t>(e.mark.line) + 1, "YAML: " + e.msg);
  } catch (const YAML::Exception& e) {
    ThrowInputError(file, std::string("cannot read: ") + e.what());
  }
  // A yaml-cpp exception that the checks below missed still becomes an InputError with its
  // line (found by fuzz_config: a key that is itself a mapping).
  try {
    DaemonConfig c;
    c.file = file;
    const Reader r(file);
    if (!root || root.IsNull()) return c;  // an empty file: every default
    r.Keys(root, "",
           {"camera_name", "map", "source", "intrinsics", "cameras", "rig", "extractor", "matcher",
            "pose", "tracking", "pipeline", "tf", "dds", "status", "log"});
    r.Get(root, "map", "", &c.map);
    const bool camera_list = static_cast<bool>(root["cameras"]);
    if (camera_list) {
      for (const char* key : {"camera_name", "source", "intrinsics"}) {
        if (root[key]) {
          r.Fail(root[key], key,
                 "with a cameras: list, each camera has its own (cameras[i]." +
                     std::string(key == std::string("camera_name") ? "name" : key) + ")");
        }
      }
      ReadCameras(r, root["cameras"], &c);
    } else {
      CameraConfig& only = c.cameras.front();
      r.Get(root, "camera_name", "", &only.name);
      if (const YAML::Node s = r.Section(root, "source", ""); s) {
        ReadSource(r, s, "source", &only);
      }
      ReadIntrinsics(r, root["intrinsics"], "intrinsics", &only.intrinsics);
    }
    if (const YAML::Node g = r.Section(root, "rig", ""); g) {
      r.Keys(g, "rig", {"name", "sync_window_ms", "max_wait_ms"});
      c.rig.emplace();
      r.Get(g, "name", "rig", &c.rig->name);
      r.Get(g, "sync_window_ms", "rig", &c.rig->sync_window_ms);
      r.Get(g, "max_wait_ms", "rig", &c.rig->max_wait_ms);
      r.Checked(g, "rig", [&] { c.rig->Check(); });
    }
    ReadLocalizer(r, root, &c.localizer, &c.extractor_from_map, &c.first_octave_given);
    if (const YAML::Node t = r.Section(root, "tracking", ""); t) {
      r.Keys(t, "tracking",
             {"constant_velocity", "max_prediction_gap_s", "initial_pose_window_px",
              "recovery_window_px"});
      r.Get(t, "constant_velocity", "tracking", &c.tracking.constant_velocity);
      r.Get(t, "max_prediction_gap_s", "tracking", &c.tracking.max_prediction_gap_s);
      r.Get(t, "initial_pose_window_px", "tracking", &c.tracking.initial_pose_window_px);
      r.Get(t, "recovery_window_px", "tracking", &c.tracking.recovery_window_px);
      r.Checked(t, "tracking", [&] { c.tracking.Check(); });
    }
    if (const YAML::Node p = r.Section(root, "pipeline", ""); p) {
      r.Keys(p, "pipeline",
             {"drop_policy", "queue_capacity", "extract_workers", "extract_threads",
              "max_keypoints", "stall_timeout_ms", "stop_timeout_ms"});
      std::optional<DropPolicy> policy;
      r.Choice(p, "drop_policy", "pipeline", &policy,
               {{"auto", std::nullopt},
                {"newest_wins", DropPolicy::kNewestWins},
                {"lossless", DropPolicy::kLossless}});
      c.drop_policy_auto = !policy.has_value();
      if (policy) c.pipeline.policy = *policy;
      r.Get(p, "queue_capacity", "pipeline", &c.pipeline.queue_capacity);
      // "auto" (the default) or a number; a number turns auto off for both.
      for (const char* key : {"extract_workers", "extract_threads"}) {
        if (p[key] && !(p[key].IsScalar() && p[key].Scalar() == "auto")) c.extraction_auto = false;
      }
      if (!c.extraction_auto) {
        for (const auto& [key, value] :
             {std::pair{"extract_workers", &c.pipeline.extract_workers},
              std::pair{"extract_threads", &c.pipeline.extract_threads}}) {
          if (p[key] && p[key].Scalar() == "auto") {
            r.Fail(p[key], std::string("pipeline.") + key,
                   "\"auto\" goes with auto: set both extract_workers and extract_threads");
          }
          r.Get(p, key, "pipeline", value);
        }
      }
      r.Get(p, "max_keypoints", "pipeline", &c.pipeline.max_keypoints);
      r.Get(p, "stall_timeout_ms", "pipeline", &c.pipeline.stall_timeout_ms);
      r.Get(p, "stop_timeout_ms", "pipeline", &c.stop_timeout_ms);
      r.Checked(p, "pipeline", [&] {
        c.pipeline.Check();
        CheckStopTimeout(c.stop_timeout_ms);
      });
    }
    if (const YAML::Node t = r.Section(root, "tf", ""); t) ReadTf(r, t, camera_list, &c);
    if (const YAML::Node d = r.Section(root, "dds", ""); d) {
      if (d["frame_id"]) r.Fail(d["frame_id"], "dds.frame_id", "moved to tf.map_frame");
      r.Keys(d, "dds",
             {"domain", "profiles", "allow_lan", "discovery_server", "deadline_ms",
              "pose_reliability", "initial_pose", "diagnostics", "map_points", "wait_for_readers",
              "wait_for_readers_s", "inputs", "security"});
      r.Get(d, "domain", "dds", &c.dds.domain);
      r.Get(d, "initial_pose", "dds", &c.dds.read_initial_pose);
      r.Get(d, "diagnostics", "dds", &c.dds.publish_diagnostics);
      r.Get(d, "map_points", "dds", &c.dds.publish_map_points);
      r.Get(d, "profiles", "dds", &c.dds.profiles);
      r.Get(d, "allow_lan", "dds", &c.dds.allow_lan);
      ReadDiscoveryServer(r, d, &c.dds.discovery_server);
      r.Get(d, "deadline_ms", "dds", &c.dds.deadline_ms);
      r.Choice(d, "pose_reliability", "dds", &c.dds.pose_reliability,
               {{"profile", dds::PoseReliability::kProfile},
                {"reliable", dds::PoseReliability::kReliable},
                {"best_effort", dds::PoseReliability::kBestEffort}});
      r.Get(d, "wait_for_readers", "dds", &c.dds.wait_for_readers);
      r.Get(d, "wait_for_readers_s", "dds", &c.dds.wait_for_readers_s);
      if (const YAML::Node in = r.Section(d, "inputs", "dds"); in) {
        dds::InputCheckOptions& o = c.dds.inputs;
        r.Keys(in, "dds.inputs",
               {"max_future_s", "initial_pose_min_interval_s", "map_margin_m", "max_odom_past_s",
                "max_odom_speed_mps", "max_odom_turn_rate_rps"});
        r.Get(in, "max_future_s", "dds.inputs", &o.max_future_s);
        r.Get(in, "initial_pose_min_interval_s", "dds.inputs", &o.initial_pose_min_interval_s);
        r.Get(in, "map_margin_m", "dds.inputs", &o.map_margin_m);
        r.Get(in, "max_odom_past_s", "dds.inputs", &o.max_odom_past_s);
        r.Get(in, "max_odom_speed_mps", "dds.inputs", &o.max_odom_speed_mps);
        r.Get(in, "max_odom_turn_rate_rps", "dds.inputs", &o.max_odom_turn_rate_rps);
        r.Checked(in, "dds.inputs", [&] { o.Check(); });
      }
      if (const YAML::Node s = r.Section(d, "security", "dds"); s) {
        ReadSecurity(r, s, &c.dds.security);
      }
    }
    if (const YAML::Node s = r.Section(root, "status", ""); s) {
      r.Keys(s, "status", {"period_ms"});
      r.Get(s, "period_ms", "status", &c.status_period_ms);
    }
    if (const YAML::Node l = r.Section(root, "log", ""); l) {
      r.Keys(l, "log", {"level"});
      r.Get(l, "level", "log", &c.log_level);
    }
    // A relative map, replay or profiles path is relative to the config file's folder.
    const std::filesystem::path base = file.parent_path();
    std::vector<std::filesystem::path*> paths = {&c.map, &c.dds.profiles};
    if (c.dds.security.keystore) paths.push_back(&*c.dds.security.keystore);
    for (CameraConfig& camera : c.cameras) paths.push_back(&camera.replay.path);
    for (std::filesystem::path* p : paths) {
      if (!p->empty() && p->is_relative()) *p = base / *p;
    }
    r.Checked(root, "(config)", [&] { c.Check(); });
    return c;
  } catch (const YAML::Exception& e) {
    if (e.mark.is_null()) ThrowInputError(file, "YAML: " + e.msg);
    ThrowInputError(file, static_cast<std::size_t>(e.mark.line) + 1, "YAML: " + e.msg);
  }
}

namespace {

// "N" or "max" into every camera's pacing.
void ApplyFps(const std::string& text, CameraConfig* camera) {
  if (text == ReplayPacingName(ReplayPacing::kAsFastAsPossible)) {
    camera->replay.pacing = ReplayPacing::kAsFastAsPossible;
    return;
  }
  double fps = 0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), fps);
  if (error != std::errc() || end != text.data() + text.size() || !(fps > 0)) {
    throw InputError(fmt::format("--fps: expected a positive number or 'max', got '{}'", text));
  }
  camera->replay.pacing = ReplayPacing::kFixedRate;
  camera->replay.fps = fps;
  camera->v4l2.fps = fps;
}

// The command line's cameras in place of the config's.
std::vector<CameraConfig> CamerasOf(const std::vector<CameraOverride>& given,
                                    const std::vector<CameraConfig>& configured) {
  std::vector<CameraConfig> cameras;
  for (std::size_t i = 0; i < given.size(); ++i) {
    const CameraOverride& o = given[i];
    if (o.replay && o.device) {
      throw InputError("--replay and --device: give one source per camera, not both");
    }
    CameraConfig camera = configured[std::min(i, configured.size() - 1)];
    camera.field = given.size() > 1 ? fmt::format("camera {} of the command line: ", i + 1) : "";
    if (o.device) {
      camera.source = SourceType::kV4l2;
      camera.v4l2.device = *o.device;
    }
    if (o.replay) {
      camera.source = SourceType::kReplay;
      camera.replay.path = *o.replay;
    }
    if (o.name) {
      camera.name = *o.name;
    } else if (given.size() > 1) {
      throw InputError(fmt::format(
          "--camera-name: camera {} of the command line has none (give one after each --replay "
          "or --device when there are several)",
          i + 1));
    }
    // Past the config's cameras, a copy of the last one: its frame and mounting are not this
    // camera's.
    if (i >= configured.size()) {
      camera.camera_frame.clear();
      camera.base_from_camera = Rigid3();
    }
    cameras.push_back(std::move(camera));
  }
  return cameras;
}

}  // namespace

void ApplyOverrides(const Overrides& o, DaemonConfig* c) {
  if (o.map) c->map = *o.map;
  const bool sources = std::any_of(o.cameras.begin(), o.cameras.end(),
                                   [](const CameraOverride& k) { return k.replay || k.device; });
  if (sources) {
    c->cameras = CamerasOf(o.cameras, c->cameras);
  } else if (!o.cameras.empty()) {
    if (o.cameras.size() > 1 || c->cameras.size() > 1) {
      throw InputError(
          "--camera-name: names a camera of the command line (after its --replay or --device), "
          "or the config's only camera");
    }
    c->cameras.front().name = *o.cameras.front().name;
  }
  if (o.fps) {
    for (CameraConfig& camera : c->cameras) ApplyFps(*o.fps, &camera);
  }
  if (o.dds_domain) c->dds.domain = *o.dds_domain;
  if (o.discovery_server) {
    dds::ParseDiscoveryServers(*o.discovery_server, "--discovery-server", /*require_port=*/true);
    c->dds.discovery_server = *o.discovery_server;
  }
  if (o.log_level) c->log_level = *o.log_level;
  if (o.wait_for_readers) c->dds.wait_for_readers = *o.wait_for_readers;
  if (o.enclave) c->dds.security.enclave = *o.enclave;
  c->Check();
}

std::string ResolveSecurity(DaemonConfig* config) {
  const security::Resolved resolved =
      security::ResolveEnclave(config->dds.security, "/sextant/sextantd");
  config->dds.enclave = resolved.files;
  return resolved.warning;
}

PipelineOptions PipelineFor(const DaemonConfig& config, const CameraConfig& camera) {
  PipelineOptions options = config.pipeline;
  const bool unpaced_replay = camera.source == SourceType::kReplay &&
                              camera.replay.pacing == ReplayPacing::kAsFastAsPossible;
  if (config.drop_policy_auto) {
    options.policy = unpaced_replay ? DropPolicy::kLossless : DropPolicy::kNewestWins;
  }
  if (config.extraction_auto) {
    // Measured in docs/daemon.md ("Extraction on two cores"): two threads on each frame give the
    // lowest latency, which a source with a clock wants (a camera, a paced replay, whatever the
    // drop policy); two workers taking frames in turn give the most frames per second, which a
    // replay at max wants, having no clock to keep. Several cameras share the cores evenly, so
    // that none waits on another's threads.
    const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    const int share = std::clamp(cores / static_cast<int>(config.cameras.size()), 1, 2);
    options.extract_workers = unpaced_replay ? share : 1;
    options.extract_threads = unpaced_replay ? 1 : share;
  }
  return options;
}

dds::PublisherOptions PublisherOptionsFor(const DaemonConfig& config, const CameraConfig& camera) {
  dds::PublisherOptions options = config.dds;
  options.camera = camera.name;
  options.tf.camera_frame = camera.camera_frame;
  options.tf.base_from_camera = camera.base_from_camera;
  if (config.rig) {
    options.tf.role = dds::TfOptions::Role::kRigCamera;
    options.read_initial_pose = false;
    options.publish_map_points = false;
  }
  return options;
}

dds::PublisherOptions RigPublisherOptions(const DaemonConfig& config) {
  dds::PublisherOptions options = config.dds;
  options.camera = config.rig ? config.rig->name : "rig";
  options.tf.role = dds::TfOptions::Role::kRigBody;
  options.tf.camera_frame.clear();
  options.tf.base_from_camera = Rigid3();
  return options;
}

FrameSetOptions FrameSetsFor(const DaemonConfig& config) {
  FrameSetOptions sets;
  sets.cameras = static_cast<int>(config.cameras.size());
  if (config.rig) {
    sets.window_ns = static_cast<std::int64_t>(config.rig->sync_window_ms * 1e6);
    sets.max_wait_ns = static_cast<std::int64_t>(config.rig->max_wait_ms * 1e6);
  }
  return sets;
}

void RigConfig::Check() const {
  if (!dds::IsValidCameraName(name)) {
    throw InputError(fmt::format(
        "rig.name: '{}' is not a name ([A-Za-z][A-Za-z0-9_]*, at most {} characters, not 'all')",
        name, dds::kMaxCameraNameLength));
  }
  if (!(sync_window_ms >= 0 && sync_window_ms <= 1000)) {
    throw InputError("rig.sync_window_ms must be in [0, 1000]");
  }
  if (!(max_wait_ms >= 0 && max_wait_ms <= 5000)) {
    throw InputError("rig.max_wait_ms must be in [0, 5000]");
  }
}

std::string CheckSourceDecoders(const DaemonConfig& config) {
  for (const CameraConfig& camera : config.cameras) {
    if (camera.source != SourceType::kReplay) continue;
    const std::filesystem::path& path = camera.replay.path;
    std::error_code error;
    if (!std::filesystem::is_regular_file(path, error) || path.extension() == ".txt") continue;
    if (IsImageFile(path)) continue;  // PNG and JPEG need nothing; the others say so when read
    std::string missing;
    if (LoadOpenCvCodecs(&missing) != nullptr) continue;
    return camera.field + "source.replay.path " + path.string() + ": " + missing;
  }
  return "";
}

}  // namespace sextant::daemon
