#include "loop/messages.hpp"

namespace egohumanoid {

const char* mode_name(Mode m) {
  switch (m) {
    case Mode::kIdle: return "IDLE";
    case Mode::kRunning: return "RUNNING";
    case Mode::kHold: return "HOLD";
    case Mode::kFault: return "FAULT";
    case Mode::kEstop: return "ESTOP";
  }
  return "UNKNOWN";
}

}  // namespace egohumanoid
