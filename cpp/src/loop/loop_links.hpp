#pragma once
// LoopLinks: everything the control thread shares with the other threads, and nothing else: the
// inputs (receive thread -> control thread) and outputs (control thread -> publisher thread),
// all lock-free and fixed-size. The LCM bridge fills and drains them; tests drive them directly.
// No LCM, no locks.

#include <atomic>
#include <cstdint>

#include "common/latest_mailbox.hpp"
#include "common/spsc_queue.hpp"
#include "loop/messages.hpp"
#include "loop/status_snapshot.hpp"

namespace egohumanoid {

struct LoopLinks {
  // Inputs. Chunks are latest-wins (a newer chunk supersedes an unread older one); states and
  // operator commands are queued (every operator command counts).
  SpscQueue<RobotState, 16> states;
  LatestMailbox<ChunkMessage> chunks;
  SpscQueue<OperatorCommand, 16> operator_commands;
  // Outputs. The control thread calls notify() after pushing.
  SpscQueue<JointCommand, 32> joint_out;
  SpscQueue<LocoCommand, 32> loco_out;
  SpscQueue<StatusSnapshot, 8> status_out;

  // Outputs the control thread could not push (a full queue to the publisher).
  std::atomic<int64_t> output_drops{0};
  // Process-wide error sequence: every error any thread reports (a rejected message, a mode
  // change with a reason, ...) takes the next number, so the newest error is the highest one.
  std::atomic<int64_t> error_seq{0};
  // Takes n numbers, returns the last (the newest error's).
  int64_t next_error_seq(int64_t n = 1) noexcept { return error_seq.fetch_add(n, std::memory_order_acq_rel) + n; }

  // Wake the publisher (control thread, after pushing outputs).
  void notify() noexcept {
    out_signal.fetch_add(1, std::memory_order_release);
    out_signal.notify_one();
  }
  std::atomic<uint32_t> out_signal{0};
};

}  // namespace egohumanoid
