// The camera models of COLMAP that Sextant reads: perspective ones (pinhole, radial, OpenCV's
// rational k1-k6 with tangential terms) and fisheye ones (OpenCV's Kannala-Brandt k1-k4, its
// radial subsets, and the thin-prism fisheye).
//
// A model maps a camera-frame point in three steps: to plane coordinates (x/z, y/z for a
// perspective model; the angle from the optical axis times the direction, "equidistant", for a
// fisheye one, which stays defined beyond 90 degrees), through the distortion, then through the
// focal lengths and principal point. Intrinsics are held in Sextant's pixel convention (pixel
// (0,0) is the centre of the top-left pixel, see pixel_convention.h); FromColmap/ToColmapParams
// convert. Every model is stored in one general form whose fields are OpenCV's names; the model
// says which are free, and for fisheye models k1-k4 are the coefficients of the angle's odd
// polynomial as in cv::fisheye.
#pragma once

#include <Eigen/Core>

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace sextant {

enum class CameraModel {
  kSimplePinhole,
  kPinhole,
  kSimpleRadial,
  kRadial,
  kOpenCV,
  kOpenCVFisheye,
  kFullOpenCV,
  kSimpleRadialFisheye,
  kRadialFisheye,
  kThinPrismFisheye,
};

// COLMAP's name for the model ("PINHOLE", ...), and back; nullopt for an unknown name.
std::string_view CameraModelName(CameraModel model);
std::optional<CameraModel> CameraModelFromName(std::string_view name);
// COLMAP's model id (cameras.bin) and back.
int CameraModelColmapId(CameraModel model);
std::optional<CameraModel> CameraModelFromColmapId(int id);
// The models Sextant reads, "SIMPLE_PINHOLE (id 0), PINHOLE (id 1), ...", for messages.
std::string CameraModelList();
// COLMAP's name for a model id, the models Sextant does not read included ("FOV" for 7);
// empty for an id COLMAP does not have.
std::string_view ColmapModelNameOfId(int id);
// Why a model cannot be read: "camera model FOV is not one Sextant reads (...)" for a model of
// COLMAP's, "unknown camera model 'X'" for another name; both list the models Sextant reads.
std::string UnsupportedCameraModelText(std::string_view name);
// Number of parameters COLMAP stores for the model, and their names in its order.
int CameraModelNumParams(CameraModel model);
std::string_view CameraModelParamNames(CameraModel model);
bool IsFisheyeModel(CameraModel model);

// Where a camera's model can be inverted: the radial distortion grows monotonically with the
// plane radius up to max_radius, which it maps to max_distorted_radius. Beyond it the lens
// folds back (a polynomial fitted to a narrower field), so a point there is not projected and a
// pixel beyond max_distorted_radius has no ray. Computed by Camera::Domain() (a scan of a few
// microseconds): code that projects many points computes it once.
struct CameraDomain {
  double max_radius = 0;            // plane radius: tan(angle) or, for fisheye, the angle
  double max_distorted_radius = 0;  // its image under the radial distortion
};

struct Camera {
  CameraModel model = CameraModel::kPinhole;
  int width = 0;
  int height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;  // pixels, Sextant convention
  // Radial: (1 + k1 r^2 + k2 r^4 + k3 r^6) / (1 + k4 r^2 + k5 r^4 + k6 r^6) for perspective
  // models; 1 + k1 t^2 + k2 t^4 + k3 t^6 + k4 t^8 of the angle t for fisheye ones.
  double k1 = 0, k2 = 0, k3 = 0, k4 = 0, k5 = 0, k6 = 0;
  double p1 = 0, p2 = 0;    // tangential (decentering), OpenCV's
  double sx1 = 0, sy1 = 0;  // thin prism (THIN_PRISM_FISHEYE only): sx1 r^2, sy1 r^2

  // From the model's parameter list in COLMAP's order and pixel convention; throws InputError
  // on a wrong count, a value that is not finite, or parameters that are not valid. A size of
  // 0x0 is allowed here (intrinsics that the frames give a size later).
  static Camera FromColmap(CameraModel model, int width, int height,
                           const std::vector<double>& colmap_params);
  // The same list in Sextant's pixel convention (what `--intrinsics NAME:...` gives).
  static Camera FromParams(CameraModel model, int width, int height,
                           const std::vector<double>& params);
  std::vector<double> ToColmapParams() const;
  std::vector<double> ToParams() const;  // Sextant's pixel convention

  bool operator==(const Camera&) const = default;

  bool IsFisheye() const { return IsFisheyeModel(model); }
  bool HasDistortion() const;

  // Plane coordinates of a camera-frame point (see the top of this file), and the unit ray of
  // plane coordinates.
  Eigen::Vector2d PlaneFromCam(const Eigen::Vector3d& point_in_cam) const;
  Eigen::Vector3d CamFromPlane(const Eigen::Vector2d& plane) const;
  // Distorts plane coordinates, and inverts that by Newton's method (radius first, then the
  // tangential terms); exact for undistorted models. Undistort converges for distorted radii
  // below Domain().max_distorted_radius, where the radial map is monotonic.
  Eigen::Vector2d Distort(const Eigen::Vector2d& plane) const;
  Eigen::Vector2d Undistort(const Eigen::Vector2d& distorted) const;
  // d Distort / d plane.
  Eigen::Matrix2d DistortJacobian(const Eigen::Vector2d& plane) const;

  // Projects a point in camera coordinates to pixels (z > 0 expected for perspective models),
  // without the domain check.
  Eigen::Vector2d ImageFromCam(const Eigen::Vector3d& point_in_cam) const;
  // d ImageFromCam / d point, the Jacobian pose refinement needs. At a unit ray b it is also
  // the first-order pixel error of a point p seen along b: J(b) p / (b . p).
  Eigen::Matrix<double, 2, 3> ImageFromCamJacobian(const Eigen::Vector3d& point_in_cam) const;
  // Unit ray through a pixel, without the domain check.
  Eigen::Vector3d CamRayFromImage(const Eigen::Vector2d& pixel) const;
  // Normalized coordinates (x/z, y/z) of the ray through a pixel: perspective rays only.
  Eigen::Vector2d NormalizedFromImage(const Eigen::Vector2d& pixel) const;

  CameraDomain Domain() const;
  // Checked versions: false when the point is behind a perspective camera or beyond the
  // domain, or the pixel's distorted radius is beyond it.
  bool Project(const Eigen::Vector3d& point_in_cam, const CameraDomain& domain,
               Eigen::Vector2d* pixel) const;
  bool Unproject(const Eigen::Vector2d& pixel, const CameraDomain& domain,
                 Eigen::Vector3d* ray) const;

  Eigen::Matrix3d K() const;

  // Empty when valid, otherwise what is wrong ("fx must be positive and finite"). Validate
  // checks the size too; ValidateIntrinsics everything else.
  std::string Validate() const;
  std::string ValidateIntrinsics() const;
};

// The domain of the camera last asked about, computed again only when the camera changes: for
// code that projects through a camera every frame. Allocates nothing.
class CameraDomainCache {
 public:
  const CameraDomain& Of(const Camera& camera) {
    if (!camera_ || !(*camera_ == camera)) {
      camera_ = camera;
      domain_ = camera.Domain();
    }
    return domain_;
  }

 private:
  std::optional<Camera> camera_;
  CameraDomain domain_;
};

}  // namespace sextant
