// What sextantd tells its service manager (systemd's sd_notify protocol), behind an interface so
// that the daemon's readiness, reload and watchdog logic is tested in the test's own process.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

namespace sextant::daemon {

class Notifier {
 public:
  virtual ~Notifier() = default;
  // One message of the protocol: "READY=1", "RELOADING=1", "STATUS=...", "WATCHDOG=1"...
  virtual void Notify(const std::string& message) = 0;
  // The watchdog period the manager asks for (WatchdogSec=); zero when it asks for none.
  virtual std::chrono::microseconds WatchdogPeriod() = 0;
};

// sd_notify to $NOTIFY_SOCKET; nothing when the process is not run by systemd.
std::unique_ptr<Notifier> MakeSystemdNotifier();

// The service's side of the protocol: ready once the first pose is out, reloading while maps
// load, and watchdog pings only while no stage is stalled, so that systemd restarts a daemon
// whose pipeline is stuck even though its main loop still runs.
class ServiceState {
 public:
  using Clock = std::chrono::steady_clock;
  explicit ServiceState(Notifier* notifier);

  bool ready() const { return ready_; }
  // READY=1 at the first published pose; true on that call only.
  bool OnPublished(std::uint64_t poses_published);
  void OnReloadRequested();                        // RELOADING=1, once per run of reloads
  void OnLoaderIdle();                             // READY=1 again once no load is left
  void Tick(Clock::time_point now, bool stalled);  // WATCHDOG=1 every half period unless stalled
  void Status(const std::string& line);            // STATUS=line
  void Stopping();                                 // STOPPING=1

 private:
  Notifier* notifier_;
  std::chrono::microseconds watchdog_period_;
  Clock::time_point next_ping_{};
  bool ready_ = false;
  bool reloading_ = false;  // RELOADING=1 told, READY=1 not yet
};

}  // namespace sextant::daemon
