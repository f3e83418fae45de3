#pragma once
// Real-time setup of the calling process/thread, requested by config and reported, never assumed:
// the same controller runs on a laptop, in CI and on the robot (a refused request is reported on
// start-up and in the status message; loop.require_realtime makes a refused SCHED_FIFO fatal).

#include <cstddef>
#include <string>

namespace egohumanoid {

struct RealtimeResult {
  bool ok = false;
  std::string what;  // what was obtained, or why not
};

// SCHED_FIFO at this priority for the calling thread (priority <= 0: not requested).
RealtimeResult request_fifo(int priority);

// mlockall(MCL_CURRENT | MCL_FUTURE), then touch prefault_stack_bytes of the calling thread's
// stack and a heap reserve of prefault_heap_bytes (kept mapped), so the loop takes no page fault
// later. Needs CAP_IPC_LOCK or a large enough RLIMIT_MEMLOCK (ulimit -l).
RealtimeResult lock_memory(size_t prefault_stack_bytes = 512 * 1024, size_t prefault_heap_bytes = 8 * 1024 * 1024);

}  // namespace egohumanoid
