// libFuzzer target: COLMAP model files, text or (compiled with SEXTANT_FUZZ_BINARY) binary. The
// first byte picks the file (cameras, images, points3D); the readers run in the order a model
// folder is read, then the consistency check.
#include <cstdint>
#include <sstream>
#include <string>

#include "sextant/core/error.h"
#include "sextant/sfm/colmap.h"

#ifdef SEXTANT_FUZZ_BINARY
#define SEXTANT_READ(kind) sextant::ReadColmap##kind##Binary
#else
#define SEXTANT_READ(kind) sextant::ReadColmap##kind##Text
#endif

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  sextant::Reconstruction rec;
  // A valid camera and image so that images.txt and points3D.txt reach their deeper checks.
  std::istringstream cameras("1 PINHOLE 640 480 500 500 320 240\n");
  std::istringstream images("1 1 0 0 0 0 0 0 1 a.png\n100 100 1 200 200 -1\n");
  try {
    std::istringstream in(text);
    switch (data[0] % 3) {
      case 0:
        SEXTANT_READ(Cameras)(in, "cameras.txt", &rec);
        break;
      case 1:
        sextant::ReadColmapCamerasText(cameras, "cameras.txt", &rec);
        SEXTANT_READ(Images)(in, "images.txt", &rec);
        break;
      default:
        sextant::ReadColmapCamerasText(cameras, "cameras.txt", &rec);
        sextant::ReadColmapImagesText(images, "images.txt", &rec);
        SEXTANT_READ(Points3D)(in, "points3D.txt", &rec);
        break;
    }
    sextant::CheckColmapConsistency(rec, "model");
  } catch (const sextant::InputError&) {
  }
  return 0;
}
