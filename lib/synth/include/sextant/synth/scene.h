// The built-in desk scene: a table top with a few dozen textured blocks (some stacked), a floor
// and optional walls or a closed room, all boxes, and exact ray casting against them.
//
// World frame: metres, z up, the table top is the plane z = 0 with the table centred on the
// origin (1.2 m along x, 0.8 m along y), the floor at z = -0.75. Boxes are axis-aligned up to a
// rotation about the vertical axis.
#pragma once

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <vector>

namespace sextant::synth {

struct SceneOptions {
  std::uint64_t seed = 1;
  int num_blocks = 36;             // blocks on the table, stacked ones included
  double stacked_fraction = 0.25;  // share of the blocks that stand on another block
  bool walls = false;              // two walls behind the table (at y = +1.0 and x = -1.2)
  // The walls' two and two more (y = -1.0, x = +1.2): a closed room, so that a camera looking
  // away from the table still sees texture (`synth --rig`). Implies walls.
  bool room = false;
  // Texel size on blocks in metres; the table, walls and floor use multiples of it. About a
  // pixel at 0.8 m with the default camera, so that the texture is sharp in every view.
  double block_texel = 0.00075;

  void Check() const;  // throws InputError naming the field
};

enum class SurfaceKind : std::uint8_t { kFloor, kTable, kLeg, kWall, kBlock };

// A box: centre, half sizes along its own axes, rotated by `yaw` about world z. Faces are
// numbered 2 * axis + (0 for the + side, 1 for the - side): 0 +x, 1 -x, 2 +y, 3 -y, 4 +z, 5 -z.
struct Box {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  Eigen::Vector3d half_size = Eigen::Vector3d::Ones();
  double yaw = 0;
  SurfaceKind kind = SurfaceKind::kBlock;
  double cos_yaw = 1, sin_yaw = 0;  // cached by Scene::Add
};

// A face's texture: BGR, 8 bits, one texel every `texel` metres along the face's two tangents.
struct Texture {
  cv::Mat bgr;
  double texel = 0.001;
};

// Where a ray first meets the scene.
struct Hit {
  double t = 0;  // ray parameter: origin + t * direction
  int box = -1;
  int face = -1;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();   // world
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // world, unit, outward
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();      // metres on the face, from its corner
  // Identifies the face: 6 * box + face.
  int SurfaceId() const { return 6 * box + face; }
};

class Scene {
 public:
  // Appends a box whose six faces use textures [6 * index, 6 * index + 6); returns the index.
  int Add(const Box& box);

  // The nearest hit with t > t_min, or false when the ray leaves the scene.
  bool Intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, Hit* hit,
                 double t_min = 1e-9) const;
  // Unshaded colour (BGR in [0, 1]) at a hit, bilinear in the face's texture.
  Eigen::Vector3d Albedo(const Hit& hit) const;
  // Lambertian colour (BGR in [0, 1]) under the fixed directional light plus ambient.
  Eigen::Vector3d Shade(const Hit& hit) const;
  // The background seen by rays that meet nothing (BGR in [0, 1]).
  Eigen::Vector3d Background() const { return {0.85, 0.8, 0.75}; }

  // Size of face `face` of box `box` in metres, along its (u, v) tangents.
  Eigen::Vector2d FaceSize(int box, int face) const;
  // A point on a face from its (u, v) coordinates, and the face's outward normal.
  Eigen::Vector3d FacePoint(int box, int face, const Eigen::Vector2d& uv) const;
  Eigen::Vector3d FaceNormal(int box, int face) const;

  std::vector<Box> boxes;
  std::vector<Texture> textures;  // 6 per box
  int table = -1;                 // index of the table-top box (its face 4 is the plane z = 0)
  Eigen::Vector3d light_direction = Eigen::Vector3d(0.35, -0.45, 0.82).normalized();  // to light
  double ambient = 0.35;
  double diffuse = 0.65;

 private:
  // Boxes that are always tested, and blocks behind one bounding box of their own.
  std::vector<int> large_;
  std::vector<int> blocks_;
  Eigen::Vector3d blocks_min_ = Eigen::Vector3d::Constant(1e300);
  Eigen::Vector3d blocks_max_ = Eigen::Vector3d::Constant(-1e300);
};

// The desk scene for the options: same options, same scene, byte for byte.
Scene BuildScene(const SceneOptions& options);

}  // namespace sextant::synth
