#pragma once
// Helpers for the C ABI shims: the thread-local last error and an exception firewall.

#include <exception>
#include <string>

#include "egohumanoid_c.h"

namespace egohumanoid::capi {

void set_last_error(std::string msg);
void clear_last_error();
const char* last_error_cstr();

// Run f() (returning an int status); any exception becomes EGO_ERR_INTERNAL with its message.
template <class F>
int guarded(const char* fn, F&& f) noexcept {
  try {
    clear_last_error();
    return f();
  } catch (const std::exception& e) {
    set_last_error(std::string(fn) + ": " + e.what());
  } catch (...) {
    set_last_error(std::string(fn) + ": unknown exception");
  }
  return EGO_ERR_INTERNAL;
}

inline int fail(int status, std::string msg) {
  set_last_error(std::move(msg));
  return status;
}

}  // namespace egohumanoid::capi
