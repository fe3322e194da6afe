#include "sextant/image/opencv_codecs.h"

#include <dlfcn.h>

#include <cstdlib>
#include <vector>

namespace sextant {
namespace {

constexpr const char* kPluginName = "libsextant_opencv_codecs.so";

// Where the plugin is: $SEXTANT_OPENCV_CODECS alone when set (tests, unusual installs); else
// beside an installed program (<prefix>/bin or sbin, then <prefix>/<libdir>/sextant), then in
// the build tree this program was built in.
std::vector<std::filesystem::path> PluginCandidates() {
  std::vector<std::filesystem::path> candidates;
  if (const char* forced = std::getenv("SEXTANT_OPENCV_CODECS"); forced != nullptr) {
    candidates.emplace_back(forced);
    return candidates;
  }
  // /proc/self/exe, not argv[0] (dladdr's answer for a program): a program started through
  // PATH has only its bare name there.
  std::error_code error;
  const std::filesystem::path program = std::filesystem::read_symlink("/proc/self/exe", error);
  if (!error) {
    candidates.push_back(program.parent_path().parent_path() / SEXTANT_INSTALL_LIBDIR / "sextant" /
                         kPluginName);
  }
  candidates.push_back(std::filesystem::path(SEXTANT_PLUGIN_BUILD_DIR) / kPluginName);
  return candidates;
}

struct Loaded {
  OpenCvCodecs* codecs = nullptr;
  std::string error;
};

Loaded Load() {
  Loaded loaded;
  std::string tried;
  for (const std::filesystem::path& candidate : PluginCandidates()) {
    std::error_code error;
    if (!std::filesystem::exists(candidate, error)) {
      tried += (tried.empty() ? "" : ", ") + candidate.string() + " (missing)";
      continue;
    }
    // Never unloaded: its objects are in use until the process exits.
    void* handle = dlopen(candidate.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (handle == nullptr) {
      const char* why = dlerror();
      tried += (tried.empty() ? "" : ", ") + candidate.string() + " (" +
               (why != nullptr ? why : "dlopen failed") + ")";
      continue;
    }
    using EntryPoint = OpenCvCodecs* (*)();
    auto entry = reinterpret_cast<EntryPoint>(dlsym(handle, kOpenCvCodecsEntryPoint));
    if (entry == nullptr || (loaded.codecs = entry()) == nullptr) {
      tried += (tried.empty() ? "" : ", ") + candidate.string() + " (no " +
               kOpenCvCodecsEntryPoint + ")";
      continue;
    }
    return loaded;
  }
  loaded.error = std::string("the OpenCV codecs plugin ") + kPluginName +
                 " (needed for video files and images other than PNG and JPEG) is not " +
                 "available: tried " + tried;
  return loaded;
}

}  // namespace

OpenCvCodecs* LoadOpenCvCodecs(std::string* error) {
  static const Loaded loaded = Load();  // once, thread-safe
  if (loaded.codecs == nullptr && error != nullptr) *error = loaded.error;
  return loaded.codecs;
}

}  // namespace sextant
