// The message of the InputError a call throws: what the tests of bad input compare.
#pragma once

#include <gtest/gtest.h>

#include <exception>
#include <string>
#include <utility>

#include "sextant/core/error.h"

namespace sextant::testing {

// What the InputError thrown by `f` says; "" when `f` throws nothing. Another exception is a
// test failure (bad input must be an InputError, which names the file and field).
template <typename F>
std::string InputErrorOf(F&& f) {
  try {
    std::forward<F>(f)();
  } catch (const InputError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected an InputError, got: " << e.what();
  }
  return "";
}

}  // namespace sextant::testing
