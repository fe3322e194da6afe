// The files the page is made of, served by name only (a fixed table: no path from a request
// ever reaches the file system).
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include "web_transport.h"

namespace sextant::view {

// The installed page (<prefix>/share/sextant/view beside /proc/self/exe's <prefix>/bin), else
// this source tree's lib/view/web; $SEXTANT_VIEW_WEB_DIR overrides both.
std::filesystem::path FindWebDir();
std::filesystem::path DefaultThreeDir();

class WebFiles {
 public:
  WebFiles(std::filesystem::path web_dir, std::filesystem::path three_dir);
  // The file's contents for a known URL path, else 404. Files are read on each request.
  HttpResponse Get(const std::string& path) const;

 private:
  std::filesystem::path web_dir_, three_dir_;
};

}  // namespace sextant::view
