#include "web_files.h"

#include <array>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string_view>

namespace sextant::view {
namespace {

enum class Root { kWeb, kThree };

struct KnownFile {
  std::string_view url;
  Root root;
  std::string_view file;  // under the root
  std::string_view content_type;
};

constexpr std::array kFiles = {
    KnownFile{"/", Root::kWeb, "index.html", "text/html; charset=utf-8"},
    KnownFile{"/index.html", Root::kWeb, "index.html", "text/html; charset=utf-8"},
    KnownFile{"/view.js", Root::kWeb, "view.js", "text/javascript; charset=utf-8"},
    KnownFile{"/charts.js", Root::kWeb, "charts.js", "text/javascript; charset=utf-8"},
    KnownFile{"/view.css", Root::kWeb, "view.css", "text/css; charset=utf-8"},
    KnownFile{"/three/three.min.js", Root::kThree, "build/three.min.js",
              "text/javascript; charset=utf-8"},
    KnownFile{"/three/OrbitControls.js", Root::kThree, "examples/js/controls/OrbitControls.js",
              "text/javascript; charset=utf-8"},
};

}  // namespace

std::filesystem::path FindWebDir() {
  if (const char* forced = std::getenv("SEXTANT_VIEW_WEB_DIR"); forced != nullptr) return forced;
  std::error_code error;
  const std::filesystem::path program = std::filesystem::read_symlink("/proc/self/exe", error);
  if (!error) {
    const std::filesystem::path installed =
        program.parent_path().parent_path() / SEXTANT_INSTALL_DATADIR / "sextant" / "view";
    if (std::filesystem::exists(installed / "index.html", error)) return installed;
  }
  return SEXTANT_VIEW_SOURCE_WEB_DIR;
}

std::filesystem::path DefaultThreeDir() { return SEXTANT_THREE_DIR; }

WebFiles::WebFiles(std::filesystem::path web_dir, std::filesystem::path three_dir)
    : web_dir_(std::move(web_dir)), three_dir_(std::move(three_dir)) {}

HttpResponse WebFiles::Get(const std::string& path) const {
  for (const KnownFile& known : kFiles) {
    if (known.url != path) continue;
    const std::filesystem::path file =
        (known.root == Root::kWeb ? web_dir_ : three_dir_) / known.file;
    std::ifstream in(file, std::ios::binary);
    if (!in) {
      return {500, "text/plain; charset=utf-8",
              "cannot read " + file.string() +
                  (known.root == Root::kThree ? " (apt install libjs-three)\n" : "\n")};
    }
    std::ostringstream body;
    body << in.rdbuf();
    return {200, std::string(known.content_type), body.str()};
  }
  return {};
}

}  // namespace sextant::view
