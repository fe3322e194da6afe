// Loads the map file and builds its localizer on a thread of its own, so that the daemon's
// main loop keeps its status period, watchdog pings and signals while a large map loads.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "sextant/localize/localizer.h"
#include "sextant/map/keypoint_map.h"

namespace sextant::daemon {

// The map file read whole and parsed, with its id (XXH3 of the bytes: tells reloads apart).
struct LoadedMap {
  std::shared_ptr<const KeypointMap> map;
  std::string id;
};
// Throws InputError (file and field) when the file is missing, truncated or corrupt.
LoadedMap LoadMapFile(const std::filesystem::path& path);

class MapLoader {
 public:
  // What one load gave: a localizer for each camera, ready for its first frame (all on the
  // one map in memory), or why the map was refused.
  struct Result {
    std::uint64_t generation = 0;  // counts the loads, from 1
    LoadedMap loaded;
    std::vector<std::unique_ptr<Localizer>> localizers;  // one per camera; empty when refused
    std::vector<Camera> cameras;  // the cameras the localizers were sized for
    std::string error;            // why refused
    double seconds = 0;           // reading, parsing and building the localizer
    double read_seconds = 0;      // of which reading and parsing the file
  };
  // Builds camera `index`'s localizer of a freshly read map (on the loader's thread), or throws
  // InputError.
  using Builder = std::function<std::unique_ptr<Localizer>(
      const std::shared_ptr<const KeypointMap>&, std::size_t index, Camera*)>;

  MapLoader(std::filesystem::path path, std::size_t cameras, Builder build);
  ~MapLoader();  // waits for a load in progress
  MapLoader(const MapLoader&) = delete;
  MapLoader& operator=(const MapLoader&) = delete;

  // Asks for the file to be read again. Requests made while a load runs are answered by one
  // more load once it ends (the file may have changed since it was opened).
  void Request();
  // The newest finished load, if one is waiting; an older one not taken in time is dropped.
  std::optional<Result> Take();
  // A load is running or requested.
  bool busy() const;
  // A load is running (a request not yet started is dropped when the loader is deleted).
  bool loading() const;

 private:
  void Work();

  const std::filesystem::path path_;
  const std::size_t cameras_;
  const Builder build_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::uint64_t requested_ = 0;  // requests so far
  std::uint64_t answered_ = 0;   // requests that a started load answers
  std::uint64_t generation_ = 0;
  bool loading_ = false;
  bool stop_ = false;
  std::optional<Result> done_;
  std::thread thread_;  // last: starts once the members above exist
};

}  // namespace sextant::daemon
