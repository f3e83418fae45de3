#include "loop/realtime.hpp"

#include <malloc.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

namespace egohumanoid {
namespace {

__attribute__((noinline)) void touch_stack(size_t bytes) {
  volatile unsigned char* buf = static_cast<volatile unsigned char*>(alloca(bytes));
  for (size_t i = 0; i < bytes; i += 4096) buf[i] = 0;
}

}  // namespace

RealtimeResult request_fifo(int priority) {
  if (priority <= 0) return {false, "not requested"};
  sched_param sp{};
  sp.sched_priority = priority;
  const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  if (rc != 0) return {false, std::string("SCHED_FIFO refused: ") + std::strerror(rc)};
  return {true, "SCHED_FIFO priority " + std::to_string(priority)};
}

RealtimeResult lock_memory(size_t stack_bytes, size_t heap_bytes) {
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
    return {false,
            std::string("mlockall refused: ") + std::strerror(errno) + " (needs CAP_IPC_LOCK or a larger 'ulimit -l')"};
  // Keep freed heap mapped (no trimming, no mmap for large blocks), then fault in a reserve.
  mallopt(M_TRIM_THRESHOLD, -1);
  mallopt(M_MMAP_MAX, 0);
  if (heap_bytes > 0) {
    auto* p = static_cast<volatile unsigned char*>(std::malloc(heap_bytes));
    if (p == nullptr) return {false, "mlockall done, but the heap prefault could not allocate"};
    for (size_t i = 0; i < heap_bytes; i += 4096) p[i] = 0;
    std::free(const_cast<unsigned char*>(p));
  }
  touch_stack(stack_bytes);
  return {true, "memory locked, " + std::to_string(stack_bytes / 1024) + " KiB stack and " +
                    std::to_string(heap_bytes / (1024 * 1024)) + " MiB heap prefaulted"};
}

}  // namespace egohumanoid
