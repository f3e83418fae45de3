#pragma once
// Latest-wins hand-over of one trivially copyable item from one producer thread to one consumer
// thread (a lock-free triple buffer): the producer never blocks and never fails, the consumer
// always gets the newest item published since its last take, and an item published while an
// earlier one was still unread supersedes it (publish() says so, for counting). No allocation
// after construction. For action chunks: a newer chunk makes every older one obsolete.

#include <array>
#include <atomic>
#include <cstdint>
#include <type_traits>

namespace egohumanoid {

template <class T>
class LatestMailbox {
  static_assert(std::is_trivially_copyable_v<T>, "LatestMailbox holds trivially copyable items");

 public:
  // Producer only. Returns true when an unread item was superseded (dropped in favour of this one).
  bool publish(const T& item) noexcept {
    slots_[back_].item = item;
    const uint8_t prev = middle_.exchange(static_cast<uint8_t>(back_ | kFresh), std::memory_order_acq_rel);
    back_ = prev & kIndex;
    return (prev & kFresh) != 0;
  }
  // Consumer only. The newest item published since the last take(), or nullptr when none. The
  // pointer stays valid (and the item unchanged) until the consumer's next take().
  const T* take() noexcept {
    if ((middle_.load(std::memory_order_relaxed) & kFresh) == 0) return nullptr;
    const uint8_t prev = middle_.exchange(front_, std::memory_order_acq_rel);
    front_ = prev & kIndex;
    return &slots_[front_].item;
  }
  // Any thread: whether an unread item is waiting.
  bool pending() const noexcept { return (middle_.load(std::memory_order_acquire) & kFresh) != 0; }

 private:
  static constexpr uint8_t kIndex = 3, kFresh = 4;
  struct alignas(64) Slot {
    T item{};
  };
  std::array<Slot, 3> slots_{};
  alignas(64) std::atomic<uint8_t> middle_{1};
  alignas(64) uint8_t back_ = 0;   // producer's slot
  alignas(64) uint8_t front_ = 2;  // consumer's slot
};

}  // namespace egohumanoid
