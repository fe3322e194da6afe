#include "config.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <thread>

#include "sextant/core/error.h"
#include "sextant/testing/build_paths.h"
#include "sextant/testing/data.h"
#include "sextant/testing/errors.h"

namespace sextant::daemon {
namespace {

// The pipeline of a config's first camera, as the daemon resolves it.
PipelineOptions Resolved(const DaemonConfig& c) { return PipelineFor(c, c.cameras[0]); }

CameraOverride Replay(const std::string& path, std::optional<std::string> name = std::nullopt) {
  CameraOverride o;
  o.replay = path;
  o.name = std::move(name);
  return o;
}
CameraOverride Device(const std::string& device, std::optional<std::string> name = std::nullopt) {
  CameraOverride o;
  o.device = device;
  o.name = std::move(name);
  return o;
}

class ConfigTest : public ::testing::Test {
 protected:
  std::filesystem::path Write(const std::string& text) {
    const std::filesystem::path path = scratch_.path() / "sextant.yaml";
    std::ofstream(path) << text;
    return path;
  }
  // The message of the InputError that loading `text` throws.
  std::string ErrorOf(const std::string& text) {
    const std::filesystem::path path = Write(text);
    const std::string error = testing::InputErrorOf([&] { LoadConfig(path); });
    if (error.empty()) ADD_FAILURE() << "no error for:\n" << text;
    return error;
  }

  sextant::testing::ScratchDir scratch_;
};

// The shipped, commented config is complete and valid as it is.
TEST_F(ConfigTest, ShippedConfigLoads) {
  const DaemonConfig c = LoadConfig(testing::SourceDir() / "config/sextant.yaml");
  EXPECT_EQ(c.cameras[0].name, "sextant");
  EXPECT_EQ(c.map, "/var/lib/sextant/map.smap");
  EXPECT_EQ(c.cameras[0].source, SourceType::kV4l2);
  EXPECT_EQ(c.cameras[0].v4l2.width, 640);
  EXPECT_EQ(Resolved(c).policy, DropPolicy::kNewestWins);
  EXPECT_TRUE(c.cameras[0].replay.drop_late);
  EXPECT_EQ(c.dds.profiles, testing::SourceDir() / "config/dds/sextant-loopback.xml");
}

TEST_F(ConfigTest, ReadsValuesAndResolvesRelativePaths) {
  const DaemonConfig c = LoadConfig(Write(
      "camera_name: cam2\nmap: maps/desk.smap\nsource:\n  type: replay\n  replay:\n"
      "    path: video/rgb.txt\n    pacing: max\n    loop: true\n    drop_late: false\npipeline:\n"
      "  drop_policy: lossless\ndds:\n  domain: 42\n  profiles: ''\n  pose_reliability: "
      "best_effort\n"
      "matcher:\n  ratio: 0.7\n  guided_scale_factor: 3\n  guided_ratio: 0.85\n"
      "  guided_views_per_keypoint: 5\n"
      "pose:\n  guided_min_inlier_ratio: 0.3\ntracking:\n  recovery_window_px: 45\n"));
  EXPECT_EQ(c.cameras[0].name, "cam2");
  EXPECT_EQ(c.map, scratch_.path() / "maps/desk.smap");
  EXPECT_EQ(c.cameras[0].source, SourceType::kReplay);
  EXPECT_EQ(c.cameras[0].replay.path, scratch_.path() / "video/rgb.txt");
  EXPECT_EQ(c.cameras[0].replay.pacing, ReplayPacing::kAsFastAsPossible);
  EXPECT_TRUE(c.cameras[0].replay.loop);
  EXPECT_FALSE(c.cameras[0].replay.drop_late);
  EXPECT_EQ(Resolved(c).policy, DropPolicy::kLossless);
  EXPECT_EQ(c.dds.domain, 42);
  EXPECT_TRUE(c.dds.profiles.empty());
  EXPECT_EQ(c.dds.pose_reliability, dds::PoseReliability::kBestEffort);
  EXPECT_DOUBLE_EQ(c.localizer.matcher.ratio, 0.7);
  EXPECT_EQ(c.localizer.matcher.guided_max_keypoints, MatcherOptions{}.guided_max_keypoints);
  EXPECT_DOUBLE_EQ(c.localizer.matcher.guided_scale_factor, 3);
  EXPECT_DOUBLE_EQ(c.localizer.matcher.guided_ratio, 0.85);
  EXPECT_EQ(c.localizer.matcher.guided_views_per_keypoint, 5);
  EXPECT_DOUBLE_EQ(c.localizer.pose.guided_min_inlier_ratio, 0.3);
  EXPECT_DOUBLE_EQ(c.tracking.recovery_window_px, 45);
  EXPECT_FALSE(c.first_octave_given);  // the map's octave, at least 0
  const DaemonConfig given =
      LoadConfig(Write("map: m.smap\nextractor:\n  implementation: map\n  first_octave: 1\n"));
  EXPECT_TRUE(given.extractor_from_map);
  EXPECT_TRUE(given.first_octave_given);
  EXPECT_EQ(given.localizer.extractor.sextant_sift.first_octave, 1);
}

TEST_F(ConfigTest, ReadsTheTfTreeAndTheRosInputs) {
  const DaemonConfig c = LoadConfig(
      Write("map: m.smap\ncamera_name: desk\ntf:\n  map_frame: world\n  odom_frame: odom\n"
            "  base_frame: base_link\n  camera_in_base: {x: 0.1, y: 0, z: 0.5, qx: 0.5, qy: -0.5, "
            "qz: 0.5, qw: -0.5}\n  max_odom_age_s: 0.1\ndds:\n  initial_pose: false\n"
            "  diagnostics: false\n  map_points: false\n"));
  EXPECT_EQ(c.dds.frame_id, "world");
  EXPECT_TRUE(c.dds.tf.publish);
  EXPECT_EQ(c.dds.tf.CameraFrame("desk"), "desk_optical_frame");
  EXPECT_EQ(c.dds.tf.odom_frame, "odom");
  EXPECT_EQ(c.dds.tf.base_frame, "base_link");
  EXPECT_DOUBLE_EQ(c.cameras[0].base_from_camera.translation.z(), 0.5);
  EXPECT_DOUBLE_EQ(c.cameras[0].base_from_camera.rotation.w(), -0.5);
  EXPECT_DOUBLE_EQ(c.cameras[0].base_from_camera.rotation.y(), -0.5);
  EXPECT_DOUBLE_EQ(c.dds.tf.max_odom_age_s, 0.1);
  EXPECT_FALSE(c.dds.read_initial_pose);
  EXPECT_FALSE(c.dds.publish_diagnostics);
  EXPECT_FALSE(c.dds.publish_map_points);
}

TEST_F(ConfigTest, ReadsTheSecuritySettingsAndTheirErrorsNameTheField) {
  const DaemonConfig c = LoadConfig(
      Write("map: m.smap\ndds:\n  security:\n    enable: true\n    strategy: Permissive\n"
            "    keystore: keys\n    enclave: /robot/tracker\n"));
  EXPECT_EQ(c.dds.security.enable, true);
  EXPECT_EQ(c.dds.security.strategy, security::Strategy::kPermissive);
  EXPECT_EQ(c.dds.security.keystore, scratch_.path() / "keys");  // relative to the config
  EXPECT_EQ(c.dds.security.enclave, "/robot/tracker");
  const DaemonConfig unset = LoadConfig(Write("map: m.smap\n"));
  EXPECT_FALSE(unset.dds.security.enable.has_value());  // the environment decides
  EXPECT_FALSE(unset.dds.security.enclave.has_value());
  EXPECT_NE(ErrorOf("map: m.smap\ndds:\n  security:\n    strategy: enforce\n")
                .find(":4: dds.security.strategy: 'enforce' is not one of: Enforce, Permissive"),
            std::string::npos);
  EXPECT_NE(ErrorOf("map: m.smap\ndds:\n  security:\n    keystroe: k\n")
                .find("dds.security.keystroe: unknown key (expected one of: enable, strategy, "
                      "keystore, enclave)"),
            std::string::npos);
  // --enclave sets the enclave; resolving it with nothing there stops with the folder's name.
  DaemonConfig config = LoadConfig(Write("map: m.smap\n"));
  Overrides o;
  o.enclave = (scratch_.path() / "absent").string();
  ApplyOverrides(o, &config);
  EXPECT_NE(testing::InputErrorOf([&] {
              ResolveSecurity(&config);
            }).find("absent: no such enclave folder"),
            std::string::npos);
}

// dds.discovery_server: one "host:port", a list (position = server id), or empty; the command
// line wins over the file, the file over ROS_DISCOVERY_SERVER.
TEST_F(ConfigTest, DiscoveryServer) {
  unsetenv("ROS_DISCOVERY_SERVER");
  EXPECT_EQ(LoadConfig(Write("map: m.smap\n")).dds.discovery_server, "");
  EXPECT_EQ(LoadConfig(Write("map: m.smap\ndds:\n  discovery_server: \"\"\n")).dds.discovery_server,
            "");
  EXPECT_EQ(LoadConfig(Write("map: m.smap\ndds:\n  discovery_server: 127.0.0.1:11811\n"))
                .dds.discovery_server,
            "127.0.0.1:11811");
  DaemonConfig c = LoadConfig(Write(
      "map: m.smap\ndds:\n  discovery_server: [\"127.0.0.1:11811\", \"\", localhost:11813]\n"));
  EXPECT_EQ(c.dds.discovery_server, "127.0.0.1:11811;;localhost:11813");
  EXPECT_EQ(PublisherOptionsFor(c, c.cameras[0]).discovery_server, c.dds.discovery_server);
  Overrides o;
  o.discovery_server = "127.0.0.2:2000";
  ApplyOverrides(o, &c);
  EXPECT_EQ(c.dds.discovery_server, "127.0.0.2:2000");
  o.discovery_server = "127.0.0.2";
  const std::string cli = testing::InputErrorOf([&] { ApplyOverrides(o, &c); });
  EXPECT_NE(cli.find("--discovery-server: server 0 '127.0.0.2': no port"), std::string::npos)
      << cli;
  // A LAN server needs allow_lan (or a profiles file) with the built-in settings.
  EXPECT_EQ(LoadConfig(Write("map: m.smap\ndds:\n  allow_lan: true\n  discovery_server: "
                             "192.0.2.7:11811\n"))
                .dds.discovery_server,
            "192.0.2.7:11811");
}

TEST_F(ConfigTest, DiscoveryServerErrorsNameTheField) {
  unsetenv("ROS_DISCOVERY_SERVER");
  const auto error = [&](const std::string& value) {
    return ErrorOf("map: m.smap\ndds:\n  domain: 3\n  discovery_server: " + value + "\n");
  };
  for (const auto& [value, expected] : std::vector<std::pair<std::string, std::string>>{
           {"127.0.0.1", ":4: dds.discovery_server: server 0 '127.0.0.1': no port (host:port"},
           {"\"127.0.0.1:\"", ":4: dds.discovery_server: server 0 '127.0.0.1:': no port after ':'"},
           {"127.0.0.1:0",
            ":4: dds.discovery_server: server 0 '127.0.0.1:0': port 0 is not in "
            "1..65535"},
           {"127.0.0.1:65536", "port 65536 is not in 1..65535"},
           {"127.0.0.1:http", "'127.0.0.1:http': the port is not a number 1..65535"},
           {"\";127.0.0.1:1;:2\"", "server 2 ':2': no host"},
           {"no-such-host.invalid:11811",
            ":4: dds.discovery_server: cannot resolve host 'no-such-host.invalid'"},
           {"\"[::1]:11811\"", "IPv6 is not supported"},
           {"\";\"", ":4: dds.discovery_server: ';' names no server"},
           {"{host: a}", ":4: dds.discovery_server: expected \"host:port\" or a list of them"},
           {"[[a]]", ":4: dds.discovery_server[0]: expected one \"host:port\""},
           {"192.0.2.7:11811",
            "dds.discovery_server: server 0 '192.0.2.7' (192.0.2.7) is not on loopback"},
       }) {
    const std::string message = error(value);
    EXPECT_NE(message.find(expected), std::string::npos) << value << ": " << message;
  }
}

// ROS_DISCOVERY_SERVER as ROS 2 reads it (a port may be left out: 11811), checked with the
// config; the config's own value wins.
TEST_F(ConfigTest, DiscoveryServerFromTheEnvironment) {
  setenv("ROS_DISCOVERY_SERVER", "127.0.0.1", 1);
  EXPECT_EQ(LoadConfig(Write("map: m.smap\n")).dds.discovery_server, "");
  setenv("ROS_DISCOVERY_SERVER", "127.0.0.1:99999", 1);
  const std::string bad = ErrorOf("map: m.smap\n");
  EXPECT_NE(bad.find("ROS_DISCOVERY_SERVER: server 0 '127.0.0.1:99999': port 99999"),
            std::string::npos)
      << bad;
  EXPECT_EQ(LoadConfig(Write("map: m.smap\ndds:\n  discovery_server: 127.0.0.1:5\n"))
                .dds.discovery_server,
            "127.0.0.1:5");
  unsetenv("ROS_DISCOVERY_SERVER");
}

TEST_F(ConfigTest, TfErrorsNameTheField) {
  const std::string moved = ErrorOf("map: m.smap\ndds:\n  frame_id: world\n");
  EXPECT_NE(moved.find(":3: dds.frame_id: moved to tf.map_frame"), std::string::npos) << moved;
  const std::string no_base = ErrorOf("map: m.smap\ntf:\n  odom_frame: odom\n");
  EXPECT_NE(no_base.find("tf.base_frame: needed with tf.odom_frame"), std::string::npos) << no_base;
  const std::string quaternion =
      ErrorOf("map: m.smap\ntf:\n  camera_in_base: {qx: 1, qy: 1, qz: 0, qw: 0}\n");
  EXPECT_NE(quaternion.find(":3: tf.camera_in_base: (qx, qy, qz, qw) must be a unit quaternion"),
            std::string::npos)
      << quaternion;
  const std::string same = ErrorOf("map: m.smap\ntf:\n  camera_frame: map\n");
  EXPECT_NE(same.find("tf.camera_frame: 'map' is the map frame too"), std::string::npos) << same;
  const std::string slash = ErrorOf("map: m.smap\ntf:\n  base_frame: /base\n");
  EXPECT_NE(slash.find("tf.base_frame: '/base' is not a tf2 frame id"), std::string::npos) << slash;
  const std::string typo = ErrorOf("map: m.smap\ntf:\n  camera_in_bsae: {}\n");
  EXPECT_NE(typo.find(":3: tf.camera_in_bsae: unknown key"), std::string::npos) << typo;
}

TEST_F(ConfigTest, ReadsTheNetworkInputChecks) {
  const DaemonConfig c = LoadConfig(
      Write("map: m.smap\ndds:\n  inputs:\n    max_future_s: 0.2\n"
            "    initial_pose_min_interval_s: 2\n    map_margin_m: 1.5\n    max_odom_past_s: 3\n"
            "    max_odom_speed_mps: 2\n    max_odom_turn_rate_rps: 1\n"));
  EXPECT_DOUBLE_EQ(c.dds.inputs.max_future_s, 0.2);
  EXPECT_DOUBLE_EQ(c.dds.inputs.initial_pose_min_interval_s, 2);
  EXPECT_DOUBLE_EQ(c.dds.inputs.map_margin_m, 1.5);
  EXPECT_DOUBLE_EQ(c.dds.inputs.max_odom_past_s, 3);
  EXPECT_DOUBLE_EQ(c.dds.inputs.max_odom_speed_mps, 2);
  EXPECT_DOUBLE_EQ(c.dds.inputs.max_odom_turn_rate_rps, 1);
}

TEST_F(ConfigTest, NetworkInputCheckErrorsNameTheField) {
  const std::string speed = ErrorOf("map: m.smap\ndds:\n  inputs:\n    max_odom_speed_mps: -1\n");
  EXPECT_NE(speed.find(":4: dds.inputs: dds.inputs.max_odom_speed_mps: -1 must be > 0 m/s"),
            std::string::npos)
      << speed;
  const std::string margin = ErrorOf("map: m.smap\ndds:\n  inputs:\n    map_margin_m: 0\n");
  EXPECT_NE(margin.find("dds.inputs.map_margin_m: 0 must be > 0 metres"), std::string::npos)
      << margin;
  const std::string type = ErrorOf("map: m.smap\ndds:\n  inputs:\n    max_future_s: soon\n");
  EXPECT_NE(type.find("dds.inputs.max_future_s"), std::string::npos) << type;
  const std::string typo = ErrorOf("map: m.smap\ndds:\n  inputs:\n    max_futur_s: 1\n");
  EXPECT_NE(typo.find(":4: dds.inputs.max_futur_s: unknown key"), std::string::npos) << typo;
}

TEST_F(ConfigTest, ErrorsNameFileLineAndField) {
  const std::string typo = ErrorOf("map: m.smap\npipeline:\n  queue_capacty: 3\n");
  EXPECT_NE(typo.find("sextant.yaml:3: pipeline.queue_capacty: unknown key"), std::string::npos)
      << typo;
  EXPECT_NE(typo.find("queue_capacity"), std::string::npos) << "lists the known keys: " << typo;

  const std::string twice =
      ErrorOf("map: m.smap\npipeline:\n  queue_capacity: 3\npipeline:\n  queue_capacity: 4\n");
  EXPECT_NE(twice.find(":4: pipeline: duplicate key"), std::string::npos) << twice;

  const std::string type = ErrorOf("map: m.smap\nsource:\n  v4l2:\n    width: wide\n");
  EXPECT_NE(type.find(":4: source.v4l2.width: expected an integer, got 'wide'"), std::string::npos)
      << type;

  const std::string range = ErrorOf("map: m.smap\ndds:\n  domain: 300\n");
  EXPECT_NE(range.find("dds.domain must be in [0, 232]"), std::string::npos) << range;

  const std::string stop = ErrorOf("map: m.smap\npipeline:\n  stop_timeout_ms: 10\n");
  EXPECT_NE(stop.find(":3: pipeline: pipeline.stop_timeout_ms must be in [100, 600000]"),
            std::string::npos)
      << stop;

  // fuzz_config's finding: a key that is itself a mapping used to escape as a yaml-cpp exception.
  const std::string key = ErrorOf("map: m.smap\npipeline:\n  ? {a: 1}\n  : 2\n");
  EXPECT_NE(key.find(":3: pipeline: a key must be plain text"), std::string::npos) << key;

  const std::string choice = ErrorOf("map: m.smap\npipeline:\n  drop_policy: oldest\n");
  EXPECT_NE(
      choice.find(":3: pipeline.drop_policy: 'oldest' is not one of: auto, newest_wins, lossless"),
      std::string::npos)
      << choice;

  const std::string reliability = ErrorOf("map: m.smap\ndds:\n  pose_reliability: maybe\n");
  EXPECT_NE(reliability.find(":3: dds.pose_reliability: 'maybe' is not one of: profile, reliable, "
                             "best_effort"),
            std::string::npos)
      << reliability;

  const std::string syntax = ErrorOf("map: [unclosed\n");
  EXPECT_NE(syntax.find("sextant.yaml:"), std::string::npos) << syntax;
  EXPECT_NE(syntax.find("YAML"), std::string::npos) << syntax;

  const std::string component = ErrorOf("map: m.smap\nmatcher:\n  ratio: 1.5\n");
  EXPECT_NE(component.find(":3: matcher: "), std::string::npos) << component;
  EXPECT_NE(component.find("ratio"), std::string::npos) << component;

  const std::string factor = ErrorOf("map: m.smap\nmatcher:\n  guided_scale_factor: 0.5\n");
  EXPECT_NE(factor.find("guided_scale_factor"), std::string::npos) << factor;
  const std::string views = ErrorOf("map: m.smap\nmatcher:\n  guided_views_per_keypoint: -2\n");
  EXPECT_NE(views.find("guided_views_per_keypoint"), std::string::npos) << views;

  const std::string recovery = ErrorOf("map: m.smap\ntracking:\n  recovery_window_px: 0.5\n");
  EXPECT_NE(recovery.find("recovery_window_px"), std::string::npos) << recovery;

  const std::string local = ErrorOf("map: m.smap\nmatcher:\n  guided_max_keypoints: -5\n");
  EXPECT_NE(local.find(":3: matcher.guided_max_keypoints: must be >= 0, got -5"), std::string::npos)
      << local;

  const std::string name = ErrorOf("map: m.smap\ncamera_name: 2cam\n");
  EXPECT_NE(name.find("camera_name: '2cam' is not a camera name"), std::string::npos) << name;

  const std::string no_map = ErrorOf("camera_name: a\n");
  EXPECT_NE(no_map.find("map: no map file given"), std::string::npos) << no_map;

  const std::string replay = ErrorOf("map: m.smap\nsource:\n  type: replay\n");
  EXPECT_NE(replay.find("source.replay.path"), std::string::npos) << replay;

  const std::string boolean = ErrorOf("map: m.smap\ntracking:\n  constant_velocity: yes please\n");
  EXPECT_NE(boolean.find(":3: tracking.constant_velocity: expected true or false"),
            std::string::npos)
      << boolean;
}

TEST_F(ConfigTest, IntrinsicsOfEveryModelAsFieldsOrCalibratesText) {
  // The shipped config's intrinsics are 0: the map's camera.
  EXPECT_FALSE(
      LoadConfig(testing::SourceDir() / "config/sextant.yaml").cameras[0].intrinsics.has_value());
  const DaemonConfig fields = LoadConfig(
      Write("map: m.smap\nintrinsics:\n  model: OPENCV_FISHEYE\n  fx: 270\n  fy: 271\n"
            "  cx: 423.5\n  cy: 399.5\n  k1: -0.008\n  k2: 0.043\n  k3: -0.041\n  k4: 0.008\n"
            "  p1: 0\n  p2: 0\n"));
  ASSERT_TRUE(fields.cameras[0].intrinsics.has_value());
  EXPECT_EQ(fields.cameras[0].intrinsics->model, CameraModel::kOpenCVFisheye);
  EXPECT_DOUBLE_EQ(fields.cameras[0].intrinsics->k4, 0.008);
  const DaemonConfig text = LoadConfig(Write(
      "map: m.smap\nintrinsics: OPENCV_FISHEYE:270,271,423.5,399.5,-0.008,0.043,-0.041,0.008\n"));
  EXPECT_EQ(*text.cameras[0].intrinsics, *fields.cameras[0].intrinsics);
  const DaemonConfig kinect = LoadConfig(
      Write("map: m.smap\nintrinsics: {fx: 517.3, fy: 516.5, cx: 318.6, cy: 255.3, k1: 0.2624, "
            "k2: -0.9531, p1: -0.0054, p2: 0.0026, k3: 1.1633}\n"));
  EXPECT_EQ(kinect.cameras[0].intrinsics->model, CameraModel::kFullOpenCV);
  EXPECT_DOUBLE_EQ(kinect.cameras[0].intrinsics->k3, 1.1633);
  using ::testing::HasSubstr;
  EXPECT_THAT(ErrorOf("map: m.smap\nintrinsics:\n  model: FOV\n  fx: 300\n"),
              AllOf(HasSubstr("sextant.yaml:3: intrinsics.model: camera model FOV is not one "
                              "Sextant reads")));
  EXPECT_THAT(ErrorOf("map: m.smap\nintrinsics:\n  model: OPENCV_FISHEYE\n  fx: 300\n"
                      "  fy: 300\n  cx: 3\n  cy: 3\n  p1: 0.01\n"),
              HasSubstr("sextant.yaml:3: intrinsics: OPENCV_FISHEYE has no field p1"));
  EXPECT_THAT(ErrorOf("map: m.smap\nintrinsics: fisheye:300,300\n"),
              HasSubstr("sextant.yaml:2: intrinsics: OPENCV_FISHEYE takes 8 values"));
}

TEST_F(ConfigTest, MissingFileIsAnError) {
  EXPECT_THROW(LoadConfig(scratch_.path() / "nope.yaml"), InputError);
}

// A replay paced "max" has no clock to keep up with: under the default "auto" it is lossless,
// so every frame is tracked; an explicit newest_wins is kept.
TEST_F(ConfigTest, AnUnpacedReplayIsLosslessUnlessAskedOtherwise) {
  const std::string replay = "map: m.smap\nsource:\n  type: replay\n  replay:\n    path: v\n";
  EXPECT_EQ(Resolved(LoadConfig(Write(replay + "    pacing: max\n"))).policy,
            DropPolicy::kLossless);
  EXPECT_EQ(Resolved(LoadConfig(Write(replay + "    pacing: recorded\n"))).policy,
            DropPolicy::kNewestWins);
  EXPECT_EQ(
      Resolved(LoadConfig(Write(replay + "    pacing: max\npipeline:\n  drop_policy: auto\n")))
          .policy,
      DropPolicy::kLossless);
  DaemonConfig asked =
      LoadConfig(Write(replay + "    pacing: max\npipeline:\n  drop_policy: newest_wins\n"));
  EXPECT_EQ(Resolved(asked).policy, DropPolicy::kNewestWins);
  // --fps on the command line decides too, in both directions.
  DaemonConfig c = LoadConfig(Write(replay));
  EXPECT_EQ(Resolved(c).policy, DropPolicy::kNewestWins);
  Overrides o;
  o.fps = "max";
  ApplyOverrides(o, &c);
  EXPECT_EQ(Resolved(c).policy, DropPolicy::kLossless);
  o.fps = "30";
  ApplyOverrides(o, &c);
  EXPECT_EQ(Resolved(c).policy, DropPolicy::kNewestWins);
  o.fps = "max";
  ApplyOverrides(o, &asked);
  EXPECT_EQ(Resolved(asked).policy, DropPolicy::kNewestWins);
  EXPECT_NE(ErrorOf("map: m.smap\npipeline:\n  drop_policy: fastest\n")
                .find("'fastest' is not one of: auto, newest_wins, lossless"),
            std::string::npos);
}

// Extraction "auto": one worker with two threads on each frame; numbers are kept as given.
TEST_F(ConfigTest, ExtractionIsAutoUnlessGiven) {
  const std::string replay = "map: m.smap\nsource:\n  type: replay\n  replay:\n    path: v\n";
  const DaemonConfig lossless = LoadConfig(Write(replay + "    pacing: max\n"));
  EXPECT_EQ(Resolved(lossless).extract_workers, 2);  // throughput: frames in turn
  EXPECT_EQ(Resolved(lossless).extract_threads, 1);
  const DaemonConfig real_time = LoadConfig(Write(replay + "    pacing: fixed\n"));
  EXPECT_EQ(Resolved(real_time).extract_workers, 1);  // latency: threads on one frame
  EXPECT_EQ(Resolved(real_time).extract_threads, 2);
  // A camera keeps its clock even when every frame must be kept.
  const DaemonConfig camera =
      LoadConfig(Write("map: m.smap\npipeline:\n  drop_policy: lossless\n"));
  EXPECT_EQ(Resolved(camera).extract_workers, 1);
  EXPECT_EQ(Resolved(camera).extract_threads, 2);
  const DaemonConfig given = LoadConfig(
      Write(replay + "    pacing: max\npipeline:\n  extract_workers: 3\n  extract_threads: 2\n"));
  EXPECT_EQ(Resolved(given).extract_workers, 3);
  EXPECT_EQ(Resolved(given).extract_threads, 2);
  EXPECT_NE(ErrorOf("map: m.smap\npipeline:\n  extract_workers: 2\n  extract_threads: auto\n")
                .find(":4: pipeline.extract_threads: \"auto\" goes with auto"),
            std::string::npos);
  EXPECT_NE(ErrorOf("map: m.smap\npipeline:\n  extract_workers: 9\n  extract_threads: 1\n")
                .find("pipeline: extract_workers must be in [1, 8]"),
            std::string::npos);
}

TEST_F(ConfigTest, CommandLineOverrides) {
  DaemonConfig c = LoadConfig(Write("map: m.smap\n"));
  Overrides o;
  o.map = "/maps/other.smap";
  o.cameras = {Replay("/videos/run1")};
  o.fps = "max";
  o.dds_domain = 7;
  o.wait_for_readers = 2;
  ApplyOverrides(o, &c);
  EXPECT_EQ(c.map, "/maps/other.smap");
  EXPECT_EQ(c.dds.wait_for_readers, 2);
  EXPECT_EQ(c.cameras[0].source, SourceType::kReplay);
  EXPECT_EQ(c.cameras[0].replay.path, "/videos/run1");
  EXPECT_EQ(c.cameras[0].replay.pacing, ReplayPacing::kAsFastAsPossible);
  EXPECT_EQ(c.dds.domain, 7);
  o.fps = "25";
  ApplyOverrides(o, &c);
  EXPECT_EQ(c.cameras[0].replay.pacing, ReplayPacing::kFixedRate);
  EXPECT_DOUBLE_EQ(c.cameras[0].replay.fps, 25);
  o.fps = "fast";
  EXPECT_THROW(ApplyOverrides(o, &c), InputError);
  o.fps.reset();
  o.dds_domain = 999;
  EXPECT_THROW(ApplyOverrides(o, &c), InputError);
}

TEST_F(ConfigTest, DeviceOverrideChoosesTheCameraAndExcludesAReplay) {
  DaemonConfig c =
      LoadConfig(Write("map: m.smap\nsource:\n  type: replay\n  replay:\n    path: v\n"));
  Overrides o;
  o.cameras = {Device("fake:frames/rgb.txt?paced=1")};
  ApplyOverrides(o, &c);
  EXPECT_EQ(c.cameras[0].source, SourceType::kV4l2);
  EXPECT_EQ(c.cameras[0].v4l2.device, "fake:frames/rgb.txt?paced=1");
  o.cameras[0].replay = "/videos/run1";
  try {
    ApplyOverrides(o, &c);
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--replay and --device"), std::string::npos) << e.what();
  }
}

// A cameras: list: each entry its own name, source, lens, frame and mounting; the rest shared.
TEST_F(ConfigTest, ACameraListDescribesEachCamera) {
  const DaemonConfig c = LoadConfig(Write(
      "map: m.smap\ncameras:\n"
      "  - name: front\n    source:\n      type: replay\n      replay: {path: a/rgb.txt, pacing: "
      "max}\n"
      "    camera_in_base: {x: 0.1, y: 0, z: 0.2, qx: 0, qy: 0, qz: 0, qw: 1}\n"
      "  - name: back\n    source:\n      type: v4l2\n      v4l2: {device: /dev/video2, fps: 15}\n"
      "    intrinsics: \"500,500,320,240\"\n    camera_frame: back_cam\n"
      "tf:\n  base_frame: base_link\n"));
  ASSERT_EQ(c.cameras.size(), 2u);
  EXPECT_EQ(c.cameras[0].name, "front");
  EXPECT_EQ(c.cameras[0].source, SourceType::kReplay);
  EXPECT_EQ(c.cameras[0].replay.path, scratch_.path() / "a/rgb.txt");
  EXPECT_DOUBLE_EQ(c.cameras[0].base_from_camera.translation.z(), 0.2);
  EXPECT_FALSE(c.cameras[0].intrinsics.has_value());
  EXPECT_EQ(c.cameras[1].name, "back");
  EXPECT_EQ(c.cameras[1].source, SourceType::kV4l2);
  EXPECT_EQ(c.cameras[1].v4l2.device, "/dev/video2");
  EXPECT_EQ(c.cameras[1].v4l2.fps, 15);
  EXPECT_EQ(c.cameras[1].v4l2.width, 640);  // the single camera's default
  ASSERT_TRUE(c.cameras[1].intrinsics.has_value());
  EXPECT_DOUBLE_EQ(c.cameras[1].intrinsics->fx, 500);
  EXPECT_EQ(PublisherOptionsFor(c, c.cameras[1]).tf.CameraFrame("back"), "back_cam");
  EXPECT_EQ(PublisherOptionsFor(c, c.cameras[0]).tf.CameraFrame("front"), "front_optical_frame");
  EXPECT_EQ(PublisherOptionsFor(c, c.cameras[0]).tf.base_frame, "base_link");
  // Each camera's pipeline from its own source: the replay at max is lossless, the camera not.
  EXPECT_EQ(PipelineFor(c, c.cameras[0]).policy, DropPolicy::kLossless);
  EXPECT_EQ(PipelineFor(c, c.cameras[1]).policy, DropPolicy::kNewestWins);
}

// Two cameras share the cores: neither takes threads the other needs.
TEST_F(ConfigTest, CamerasShareTheCoresOfAutoExtraction) {
  const std::string two =
      "map: m.smap\ncameras:\n"
      "  - name: a\n    source: {type: replay, replay: {path: a, pacing: fixed}}\n"
      "  - name: b\n    source: {type: replay, replay: {path: b, pacing: max}}\n";
  const DaemonConfig c = LoadConfig(Write(two));
  const unsigned cores = std::max(2u, std::thread::hardware_concurrency());
  const PipelineOptions paced = PipelineFor(c, c.cameras[0]);
  const PipelineOptions unpaced = PipelineFor(c, c.cameras[1]);
  EXPECT_EQ(paced.extract_workers, 1);
  EXPECT_EQ(unpaced.extract_threads, 1);
  EXPECT_GE(paced.extract_threads, 1);
  EXPECT_LE(static_cast<unsigned>(paced.extract_threads + unpaced.extract_workers), cores);
  // One camera alone keeps the measured two threads on each frame.
  const DaemonConfig one =
      LoadConfig(Write("map: m.smap\nsource: {type: replay, replay: {path: a, pacing: fixed}}\n"));
  EXPECT_EQ(Resolved(one).extract_threads, 2);
}

TEST_F(ConfigTest, ACameraListRefusesAmbiguityWithTheFieldsPlace) {
  const std::string entry = "  - name: a\n    source: {type: replay, replay: {path: a}}\n";
  const std::string dup = ErrorOf("map: m.smap\ncameras:\n" + entry + entry);
  EXPECT_NE(dup.find("cameras[1].name: 'a' is the name of another camera too"), std::string::npos)
      << dup;
  const std::string top = ErrorOf("map: m.smap\ncamera_name: x\ncameras:\n" + entry);
  EXPECT_NE(top.find(":2: camera_name: with a cameras: list, each camera has its own"),
            std::string::npos)
      << top;
  const std::string tf = ErrorOf("map: m.smap\ncameras:\n" + entry + "tf:\n  camera_frame: c\n");
  EXPECT_NE(tf.find("tf.camera_frame: with a cameras: list"), std::string::npos) << tf;
  const std::string unnamed =
      ErrorOf("map: m.smap\ncameras:\n  - source: {type: replay, replay: {path: a}}\n");
  EXPECT_NE(unnamed.find(":3: cameras[0].name: every camera needs a name"), std::string::npos)
      << unnamed;
  const std::string no_path =
      ErrorOf("map: m.smap\ncameras:\n" + entry + "  - name: b\n    source: {type: replay}\n");
  EXPECT_NE(no_path.find("cameras[1].source.replay.path: no replay path given"), std::string::npos)
      << no_path;
  const std::string typo = ErrorOf("map: m.smap\ncameras:\n" + entry + "    sorce: {}\n");
  EXPECT_NE(typo.find(":5: cameras[0].sorce: unknown key"), std::string::npos) << typo;
  const std::string frames = ErrorOf("map: m.smap\ncameras:\n" + entry +
                                     "    camera_frame: cam\n  - name: b\n    source: {type: "
                                     "replay, replay: {path: b}}\n    camera_frame: cam\n");
  EXPECT_NE(frames.find("cameras[1].camera_frame: 'cam' is another camera's frame too"),
            std::string::npos)
      << frames;
  const std::string empty = ErrorOf("map: m.smap\ncameras: []\n");
  EXPECT_NE(empty.find("cameras: expected a list of cameras"), std::string::npos) << empty;
}

// rig: the cameras as one body, with a base frame; its publisher is the body's, the cameras'
// only hang below it.
TEST_F(ConfigTest, ARigNeedsABaseFrameAndANameOfItsOwn) {
  const std::string cameras =
      "map: m.smap\ncameras:\n"
      "  - name: a\n    source: {type: replay, replay: {path: a}}\n"
      "  - name: b\n    source: {type: replay, replay: {path: b}}\n";
  const DaemonConfig c = LoadConfig(
      Write(cameras + "rig:\n  name: body\n  sync_window_ms: 8\ntf:\n  base_frame: base_link\n"));
  ASSERT_TRUE(c.rig.has_value());
  EXPECT_EQ(c.rig->name, "body");
  EXPECT_EQ(FrameSetsFor(c).window_ns, 8'000'000);
  EXPECT_EQ(FrameSetsFor(c).cameras, 2);
  EXPECT_EQ(RigPublisherOptions(c).tf.role, dds::TfOptions::Role::kRigBody);
  EXPECT_EQ(RigPublisherOptions(c).tf.CameraFrame("body"), "base_link");
  const dds::PublisherOptions a = PublisherOptionsFor(c, c.cameras[0]);
  EXPECT_EQ(a.tf.role, dds::TfOptions::Role::kRigCamera);
  EXPECT_FALSE(a.read_initial_pose) << "the rig reads the body's initial pose";
  const std::string no_base = ErrorOf(cameras + "rig:\n  name: body\n");
  EXPECT_NE(no_base.find("base_frame"), std::string::npos) << no_base;
  const std::string clash = ErrorOf(cameras + "rig:\n  name: a\ntf:\n  base_frame: base_link\n");
  EXPECT_NE(clash.find("rig.name: 'a' is a camera's name too"), std::string::npos) << clash;
  const std::string window =
      ErrorOf(cameras + "rig:\n  sync_window_ms: -1\ntf:\n  base_frame: base_link\n");
  EXPECT_NE(window.find("rig.sync_window_ms must be in [0, 1000]"), std::string::npos) << window;
  const std::string typo =
      ErrorOf(cameras + "rig:\n  sync_windw_ms: 3\ntf:\n  base_frame: base_link\n");
  EXPECT_NE(typo.find("rig.sync_windw_ms: unknown key"), std::string::npos) << typo;
}

// --replay A --camera-name a --replay B --camera-name b: the command line's cameras, in order.
TEST_F(ConfigTest, RepeatedSourcesOnTheCommandLineMakeSeveralCameras) {
  DaemonConfig c = LoadConfig(Write("map: m.smap\ntf:\n  camera_frame: cam\n"));
  Overrides o;
  o.cameras = {Replay("/a/rgb.txt", "a"), Device("fake:b/rgb.txt", "b")};
  o.fps = "max";
  ApplyOverrides(o, &c);
  ASSERT_EQ(c.cameras.size(), 2u);
  EXPECT_EQ(c.cameras[0].name, "a");
  EXPECT_EQ(c.cameras[0].replay.path, "/a/rgb.txt");
  EXPECT_EQ(c.cameras[0].camera_frame, "cam");  // the config's camera, renamed
  EXPECT_EQ(c.cameras[1].name, "b");
  EXPECT_EQ(c.cameras[1].source, SourceType::kV4l2);
  EXPECT_EQ(c.cameras[1].camera_frame, "");  // not a copy of the first's frame
  EXPECT_EQ(c.cameras[1].replay.pacing, ReplayPacing::kAsFastAsPossible);  // --fps: every camera

  DaemonConfig unnamed = LoadConfig(Write("map: m.smap\n"));
  o.cameras = {Replay("/a/rgb.txt", "a"), Replay("/b/rgb.txt")};
  try {
    ApplyOverrides(o, &unnamed);
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--camera-name: camera 2 of the command line has none"),
              std::string::npos)
        << e.what();
  }
  DaemonConfig same = LoadConfig(Write("map: m.smap\n"));
  o.cameras = {Replay("/a/rgb.txt", "a"), Replay("/b/rgb.txt", "a")};
  EXPECT_THROW(ApplyOverrides(o, &same), InputError);
  // A lone --camera-name renames the only camera, as before.
  DaemonConfig renamed = LoadConfig(Write("map: m.smap\n"));
  CameraOverride name;
  name.name = "desk";
  o.cameras = {name};
  ApplyOverrides(o, &renamed);
  EXPECT_EQ(renamed.cameras[0].name, "desk");
}

}  // namespace
}  // namespace sextant::daemon
