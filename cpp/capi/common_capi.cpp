#include <string>

#include "capi_util.hpp"
#include "egohumanoid/action_spec.hpp"
#include "egohumanoid_c.h"

namespace egohumanoid::capi {
namespace {
thread_local std::string g_last_error;
}
void set_last_error(std::string msg) { g_last_error = std::move(msg); }
void clear_last_error() { g_last_error.clear(); }
const char* last_error_cstr() { return g_last_error.c_str(); }
}  // namespace egohumanoid::capi

using namespace egohumanoid;

extern "C" {

int ego_abi_version(void) { return EGO_ABI_VERSION; }

const char* ego_last_error(void) { return capi::last_error_cstr(); }

const char* ego_status_name(int status) {
  switch (status) {
    case EGO_OK: return "EGO_OK";
    case EGO_UNREACHABLE: return "EGO_UNREACHABLE";
    case EGO_REJECTED: return "EGO_REJECTED";
    case EGO_ERR_ARG: return "EGO_ERR_ARG";
    case EGO_ERR_FILE: return "EGO_ERR_FILE";
    case EGO_ERR_MODEL: return "EGO_ERR_MODEL";
    case EGO_ERR_INTERNAL: return "EGO_ERR_INTERNAL";
  }
  return nullptr;
}

int ego_action_layout(int* out, int n) {
  if (out == nullptr || n < 9) return capi::fail(EGO_ERR_ARG, "ego_action_layout: need an int[9] buffer");
  namespace s = spec;
  const int v[9] = {s::kActionDim, s::kChunkLength, s::kLeftWrist,     s::kRightWrist,   s::kLocomotion,
                    s::kGripper,   s::kDeltaHeight, s::kNumBodyJoints, s::kNumHandJoints};
  for (int i = 0; i < 9; ++i) out[i] = v[i];
  return EGO_OK;
}
}
