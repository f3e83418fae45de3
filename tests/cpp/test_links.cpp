// The lock-free hand-over between threads: SpscQueue (FIFO, bounded, never blocks) and
// LatestMailbox (latest-wins), single-threaded properties and two-thread stress tests
// (count: EGO_TEST_ITERATIONS x 10'000 items).
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <cstdlib>
#include <thread>

#include "common/latest_mailbox.hpp"
#include "common/spsc_queue.hpp"

using namespace egohumanoid;

namespace {
int64_t items(int64_t dflt_thousands) {
  const char* env = std::getenv("EGO_TEST_ITERATIONS");
  return (env ? std::max(1, std::atoi(env)) : dflt_thousands) * 1000;
}

// A payload whose words must all agree: a torn read (half old, half new) shows as a mismatch.
struct Payload {
  int64_t seq = 0;
  std::array<int64_t, 64> copy{};
  bool consistent() const {
    for (int64_t v : copy)
      if (v != seq) return false;
    return true;
  }
  static Payload of(int64_t s) {
    Payload p;
    p.seq = s;
    p.copy.fill(s);
    return p;
  }
};
}  // namespace

TEST(SpscQueue, FifoBoundedAndReusableAcrossWraps) {
  SpscQueue<int, 4> q;
  int v = 0;
  EXPECT_FALSE(q.try_pop(v));
  for (int round = 0; round < 5; ++round) {  // wraps the indices several times
    for (int i = 0; i < 4; ++i) EXPECT_TRUE(q.try_push(round * 10 + i));
    EXPECT_FALSE(q.try_push(99)) << "full: the push fails, nothing is overwritten";
    EXPECT_EQ(q.size_approx(), 4u);
    for (int i = 0; i < 4; ++i) {
      ASSERT_TRUE(q.try_pop(v));
      EXPECT_EQ(v, round * 10 + i);
    }
    EXPECT_FALSE(q.try_pop(v));
  }
}

TEST(SpscQueue, TwoThreadStressKeepsOrderAndLosesNothing) {
  SpscQueue<Payload, 8> q;
  const int64_t n = items(10);
  std::atomic<int64_t> full{0};
  std::thread producer([&] {
    for (int64_t s = 1; s <= n; ++s) {
      const Payload p = Payload::of(s);
      while (!q.try_push(p)) {
        full.fetch_add(1, std::memory_order_relaxed);
        std::this_thread::yield();
      }
    }
  });
  int64_t expect = 1, bad = 0;
  Payload p;
  while (expect <= n) {
    if (!q.try_pop(p)) {
      std::this_thread::yield();
      continue;
    }
    if (p.seq != expect || !p.consistent()) ++bad;
    expect = p.seq + 1;
  }
  producer.join();
  EXPECT_EQ(bad, 0) << "items out of order or torn";
  EXPECT_FALSE(q.try_pop(p));
}

TEST(LatestMailbox, NewestWinsAndSupersededIsReported) {
  LatestMailbox<int> m;
  EXPECT_EQ(m.take(), nullptr);
  EXPECT_FALSE(m.pending());
  EXPECT_FALSE(m.publish(1)) << "nothing unread to supersede";
  EXPECT_TRUE(m.pending());
  EXPECT_TRUE(m.publish(2));
  EXPECT_TRUE(m.publish(3));
  const int* v = m.take();
  ASSERT_NE(v, nullptr);
  EXPECT_EQ(*v, 3);
  EXPECT_EQ(m.take(), nullptr) << "taken once";
  EXPECT_FALSE(m.publish(4));
  m.publish(5);  // the consumer's pointer stays valid while the producer goes on
  v = m.take();
  ASSERT_NE(v, nullptr);
  EXPECT_EQ(*v, 5);
  for (int i = 6; i < 20; ++i) m.publish(i);
  EXPECT_EQ(*v, 5) << "the item taken is not overwritten until the next take";
  EXPECT_EQ(*m.take(), 19);
}

TEST(LatestMailbox, TwoThreadStressNeverTearsNeverGoesBackAndCountsAdd) {
  LatestMailbox<Payload> m;
  const int64_t n = items(10);
  std::atomic<bool> done{false};
  int64_t superseded = 0;
  std::thread producer([&] {
    for (int64_t s = 1; s <= n; ++s) superseded += m.publish(Payload::of(s)) ? 1 : 0;
    done.store(true, std::memory_order_release);
  });
  int64_t last = 0, taken = 0, bad = 0, backwards = 0;
  for (;;) {
    const bool finished = done.load(std::memory_order_acquire);
    if (const Payload* p = m.take()) {
      ++taken;
      if (!p->consistent()) ++bad;
      if (p->seq <= last) ++backwards;
      last = p->seq;
    } else if (finished) {
      break;
    }
  }
  producer.join();
  EXPECT_EQ(bad, 0) << "torn items";
  EXPECT_EQ(backwards, 0) << "an item older than (or equal to) one already taken";
  EXPECT_EQ(last, n) << "the last item published is always delivered";
  EXPECT_EQ(taken + superseded, n) << "every item is either taken or counted as superseded";
}
