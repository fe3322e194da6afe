// COLMAP sparse models, text (cameras.txt, images.txt, points3D.txt) and binary (*.bin).
//
// COLMAP's pixel convention (corner origin) is converted to Sextant's on reading and back on
// writing. Errors are InputError with "file:line: what was expected" for text and
// "file: byte offset N: what" for binary.
#pragma once

#include <filesystem>
#include <istream>
#include <ostream>

#include "sextant/sfm/reconstruction.h"

namespace sextant {

// Reads a model folder, text or binary, detected by which files exist. `dir` may be the model
// folder itself or a folder holding exactly one of `sparse_txt/`, `sparse_bin/`, `0/`.
Reconstruction ReadColmap(const std::filesystem::path& dir);
Reconstruction ReadColmapText(const std::filesystem::path& dir);
Reconstruction ReadColmapBinary(const std::filesystem::path& dir);

// Stream forms, for tests on in-memory files; `name` appears in error messages.
void ReadColmapCamerasText(std::istream& in, const std::string& name, Reconstruction* rec);
void ReadColmapImagesText(std::istream& in, const std::string& name, Reconstruction* rec);
void ReadColmapPoints3DText(std::istream& in, const std::string& name, Reconstruction* rec);
void ReadColmapCamerasBinary(std::istream& in, const std::string& name, Reconstruction* rec);
void ReadColmapImagesBinary(std::istream& in, const std::string& name, Reconstruction* rec);
void ReadColmapPoints3DBinary(std::istream& in, const std::string& name, Reconstruction* rec);

// Writers (used by `sextant synth` and tests), written atomically.
void WriteColmapText(const Reconstruction& rec, const std::filesystem::path& dir);
void WriteColmapBinary(const Reconstruction& rec, const std::filesystem::path& dir);

// Checks cross-references after reading: every image's camera exists, every track element
// names an existing image and a 2D point that refers back to the point. Throws InputError.
void CheckColmapConsistency(const Reconstruction& rec, const std::string& name);

}  // namespace sextant
