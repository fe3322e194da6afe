#include "map_loader.h"

#include <fmt/format.h>
#include <xxhash.h>

#include <chrono>

#include "sextant/core/error.h"
#include "sextant/core/file_bytes.h"
#include "sextant/map/map_file.h"

namespace sextant::daemon {

LoadedMap LoadMapFile(const std::filesystem::path& path) {
  const FileBytes bytes = FileBytes::Read(path);
  const std::string_view data = bytes.view();
  LoadedMap loaded;
  loaded.map = std::make_shared<const KeypointMap>(DeserializeMap(data, path.string()));
  loaded.id = fmt::format("{:016x}", XXH3_64bits(data.data(), data.size()));
  return loaded;
}

MapLoader::MapLoader(std::filesystem::path path, std::size_t cameras, Builder build)
    : path_(std::move(path)),
      cameras_(cameras),
      build_(std::move(build)),
      thread_([this] { Work(); }) {}

MapLoader::~MapLoader() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

void MapLoader::Request() {
  {
    std::lock_guard lock(mutex_);
    ++requested_;
  }
  wake_.notify_all();
}

std::optional<MapLoader::Result> MapLoader::Take() {
  std::lock_guard lock(mutex_);
  std::optional<Result> result = std::move(done_);
  done_.reset();
  return result;
}

bool MapLoader::busy() const {
  std::lock_guard lock(mutex_);
  return loading_ || requested_ > answered_;
}

bool MapLoader::loading() const {
  std::lock_guard lock(mutex_);
  return loading_;
}

void MapLoader::Work() {
  std::unique_lock lock(mutex_);
  while (true) {
    wake_.wait(lock, [this] { return stop_ || requested_ > answered_; });
    if (stop_) return;
    answered_ = requested_;  // this load reads the file after every request so far
    loading_ = true;
    Result result;
    result.generation = ++generation_;
    lock.unlock();
    const auto start = std::chrono::steady_clock::now();
    try {
      result.loaded = LoadMapFile(path_);
      result.read_seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      result.cameras.resize(cameras_);
      for (std::size_t i = 0; i < cameras_; ++i) {
        result.localizers.push_back(build_(result.loaded.map, i, &result.cameras[i]));
      }
    } catch (const std::exception& e) {
      result.localizers.clear();
      result.error = e.what();
    }
    result.seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::optional<Result> dropped;  // freed outside the lock
    lock.lock();
    dropped = std::move(done_);
    done_ = std::move(result);
    loading_ = false;
    lock.unlock();
    dropped.reset();
    lock.lock();
  }
}

}  // namespace sextant::daemon
