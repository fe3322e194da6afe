#include "notifier.h"

#include <systemd/sd-daemon.h>

namespace sextant::daemon {
namespace {

class SystemdNotifier final : public Notifier {
 public:
  void Notify(const std::string& message) override { sd_notify(0, message.c_str()); }
  std::chrono::microseconds WatchdogPeriod() override {
    std::uint64_t usec = 0;
    if (sd_watchdog_enabled(0, &usec) <= 0) return std::chrono::microseconds(0);
    return std::chrono::microseconds(usec);
  }
};

}  // namespace

std::unique_ptr<Notifier> MakeSystemdNotifier() { return std::make_unique<SystemdNotifier>(); }

ServiceState::ServiceState(Notifier* notifier)
    : notifier_(notifier), watchdog_period_(notifier->WatchdogPeriod()) {}

bool ServiceState::OnPublished(std::uint64_t poses_published) {
  if (ready_ || poses_published == 0) return false;
  ready_ = true;
  notifier_->Notify("READY=1\nSTATUS=tracking");
  return true;
}

void ServiceState::OnReloadRequested() {
  if (!reloading_) notifier_->Notify("RELOADING=1");
  reloading_ = true;
}

void ServiceState::OnLoaderIdle() {
  if (!reloading_) return;
  reloading_ = false;
  notifier_->Notify("READY=1");
}

void ServiceState::Tick(Clock::time_point now, bool stalled) {
  if (watchdog_period_.count() == 0 || stalled || now < next_ping_) return;
  notifier_->Notify("WATCHDOG=1");
  next_ping_ = now + watchdog_period_ / 2;
}

void ServiceState::Status(const std::string& line) { notifier_->Notify("STATUS=" + line); }

void ServiceState::Stopping() { notifier_->Notify("STOPPING=1"); }

}  // namespace sextant::daemon
