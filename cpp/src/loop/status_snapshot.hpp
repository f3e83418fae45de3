#pragma once
// StatusSnapshot: the control thread's part of a controller_status_t message, as plain data
// (trivially copyable, so it passes through SpscQueue). The LCM bridge's publisher adds its own
// counters (messages received and rejected, queue drops, transport latency) and picks the newest
// error of the two threads (error_seq).

#include <cstdint>

#include "loop/messages.hpp"

namespace egohumanoid {

struct StatusSnapshot {
  int64_t timestamp_us = 0;  // [us] controller clock
  Mode mode = Mode::kIdle;
  int64_t mode_since_us = 0;    // [us] controller clock, when mode was entered
  char mode_reason[160] = {0};  // "FROM -> TO: why" of that change ("" before the first); unlike
                                //   last_error, no later error replaces it
  int64_t cycles = 0, overruns = 0;
  int64_t chunks_accepted = 0;
  int64_t reject_stale = 0, reject_nonfinite = 0, reject_shape = 0, reject_bounds = 0;
  int64_t ik_unreachable = 0;
  int64_t active_chunk_seq = -1;
  int64_t last_chunk_age_us = -1;
  int64_t state_age_us = -1;
  int64_t states_out_of_order = 0;  // robot states older than the newest one, dropped
  double cycle_mean_us = 0, cycle_p99_us = 0, cycle_max_us = 0;
  // Chunk hand-over: from the receive thread's hand-off to the control thread's pickup [us]
  // (monotonic clock; includes the wait for the next cycle). -1 until a chunk was picked up.
  double chunk_pickup_p50_us = -1, chunk_pickup_p99_us = -1;
  bool realtime_priority = false;
  bool memory_locked = false;  // mlockall + prefault done (loop.lock_memory)
  int64_t error_count = 0;     // errors the control thread reported (each set last_error)
  int64_t error_seq = 0;       // process-wide sequence number of the newest of them (0: none);
                               //   filled by ControlLoop, compared with the bridge's by the publisher
  int64_t last_error_us = -1;  // [us] controller clock, when last_error was set (-1: never)
  char last_error[160] = {0};
};

}  // namespace egohumanoid
