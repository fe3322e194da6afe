// sextantd's wiring: the map, the capture source, the pipeline and the DDS writers, driven by
// signals (SIGHUP reloads the map, SIGTERM and SIGINT stop) and reporting to systemd.
#pragma once

#include "config.h"
#include "notifier.h"

namespace sextant::daemon {

// Runs until a stop signal, or the end of a replay when config.exit_at_end. Returns the exit
// code: 0 after a clean stop, 1 when start-up fails (the reason is logged).
int Run(const DaemonConfig& config);
// The same, telling `notifier` what it would tell systemd.
int Run(const DaemonConfig& config, Notifier* notifier);

}  // namespace sextant::daemon
