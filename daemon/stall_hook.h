// A fault for the tests to inject into a running sextantd: SEXTANT_TEST_STALL=STAGE:FRAME:MS
// blocks that stage for MS milliseconds when it reaches frame FRAME (a stuck stage, as the
// watchdog must see it).
#pragma once

#include <functional>

#include "sextant/pipeline/pipeline.h"

namespace sextant::daemon {

// The hook the variable asks for; empty when it is unset. Throws InputError when it is
// malformed.
std::function<void(Stage, const Frame&)> StallHookFromEnvironment();

}  // namespace sextant::daemon
