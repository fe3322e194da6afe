// Writes a file so that readers never see it half-written: the bytes go to a temporary name in
// the same folder, are flushed to disk, and are renamed over the target only when complete. On
// any failure the temporary file is removed and the target is left as it was.
#pragma once

#include <filesystem>
#include <functional>
#include <ostream>

namespace sextant {

// Calls write(stream) on a temporary file beside `path`, then renames it to `path`. Throws
// IoError (disk full, permission denied) or whatever `write` throws; nothing is left behind.
void WriteFileAtomically(const std::filesystem::path& path,
                         const std::function<void(std::ostream&)>& write);

}  // namespace sextant
