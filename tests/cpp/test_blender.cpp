// ChunkBlender: blend weights, latency drop, overlap edge cases, the discrete switch rule, every
// rejection rule with its counter, grid alignment, and no allocation after construction.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <new>
#include <random>
#include <vector>

#include "egohumanoid/blender.hpp"

#include "alloc_counter.hpp"

using namespace egohumanoid;
namespace s = egohumanoid::spec;

namespace {
constexpr int64_t P = 50'000;  // [us]
constexpr int N = s::kChunkLength;
constexpr int D = s::kActionDim;

// A valid chunk whose continuous values encode (tag, step, dim) and whose discrete values vary.
struct TestChunk {
  std::vector<float> a = std::vector<float>(static_cast<size_t>(N) * D, 0.0f);
  int64_t seq = 0;
  int64_t t_obs = 0;
  float* row(int i) { return a.data() + static_cast<size_t>(i) * D; }
  ChunkView view(int steps = N, int dim = D) const { return {seq, t_obs, 0.05, steps, dim, a.data()}; }
};

float cont_value(int tag, int step, int dim) { return 0.001f * static_cast<float>(tag) + 1e-4f * step + 1e-5f * dim; }

TestChunk make_chunk(int tag, int64_t seq, int64_t t_obs, float loco = 0.0f, float grip = 0.0f) {
  TestChunk c;
  c.seq = seq;
  c.t_obs = t_obs;
  for (int i = 0; i < N; ++i) {
    float* r = c.row(i);
    for (int d = 0; d < D; ++d) r[d] = s::is_discrete(d) ? 0.0f : cont_value(tag, i, d);
    for (int d = s::kLocomotion; d < s::kLocomotion + 3; ++d) r[d] = loco;
    r[s::kGripper] = r[s::kGripper + 1] = grip;
  }
  return c;
}

BlenderConfig cfg(int max_overlap = 10) {
  BlenderConfig c;
  c.max_overlap = max_overlap;
  return c;
}

void expect_row(const float* got, const float* want) {
  for (int d = 0; d < D; ++d) EXPECT_EQ(got[d], want[d]) << "dim " << d;
}
}  // namespace

TEST(Blender, WeightsArePapersExactly) {
  for (int m = 2; m <= 50; ++m) {
    EXPECT_EQ(ChunkBlender::weight_new(0, m), 0.0);
    EXPECT_EQ(ChunkBlender::weight_new(m - 1, m), 1.0);
    for (int i = 0; i < m; ++i) {
      EXPECT_DOUBLE_EQ(ChunkBlender::weight_new(i, m), static_cast<double>(i) / (m - 1));
      EXPECT_DOUBLE_EQ(1.0 - ChunkBlender::weight_new(i, m), 1.0 - static_cast<double>(i) / (m - 1));
    }
  }
}

TEST(Blender, DiscreteSwitchRuleIsMidpoint) {
  // m = 2: i = 0 old, i = 1 new. m = 3: w_new(1) = 0.5 -> new from i = 1. m = 10: from i = 5 (w 5/9).
  EXPECT_FALSE(ChunkBlender::switch_to_new(0, 2));
  EXPECT_TRUE(ChunkBlender::switch_to_new(1, 2));
  EXPECT_FALSE(ChunkBlender::switch_to_new(0, 3));
  EXPECT_TRUE(ChunkBlender::switch_to_new(1, 3));
  EXPECT_FALSE(ChunkBlender::switch_to_new(4, 10));
  EXPECT_TRUE(ChunkBlender::switch_to_new(5, 10));
}

TEST(Blender, DiscreteDimsSwitchOnceWhereThePlanIsHalfWay) {
  // Observed in the blended plan, not re-derived from the rule's formula: over each overlap length m
  // the discrete dims (locomotion bins, grippers) go from the old chunk's values to the new chunk's
  // exactly once, at the first row whose continuous dims (read back from the same plan) are at least
  // half-way from the old chunk to the new one. Known switch rows for a few m are checked as well.
  const int known[][2] = {{2, 1}, {3, 1}, {4, 2}, {5, 2}, {10, 5}, {11, 5}, {20, 10}};
  const int d0 = s::kLeftWrist;  // a continuous dim
  for (int m = 2; m <= 20; ++m) {
    ChunkBlender b(cfg(m));
    auto A = make_chunk(1, 1, 0, /*loco=*/1.0f, /*grip=*/0.0f);
    ASSERT_TRUE(b.submit(A.view(), 0).accepted());
    auto B = make_chunk(2, 2, 100'000, /*loco=*/-1.0f, /*grip=*/1.0f);
    const SubmitResult r = b.submit(B.view(), 230'000);  // s_now = 4, k = 2 (as above)
    ASSERT_TRUE(r.accepted());
    ASSERT_EQ(r.m, m);
    int first_new = -1;
    for (int i = 0; i < m; ++i) {
      const float* got = b.plan_row(i);
      const bool is_new = got[s::kLocomotion] == -1.0f;
      ASSERT_TRUE(is_new || got[s::kLocomotion] == 1.0f) << "m " << m << " row " << i;
      for (int d = s::kLocomotion; d < s::kLocomotion + 3; ++d) EXPECT_EQ(got[d], is_new ? -1.0f : 1.0f);
      EXPECT_EQ(got[s::kGripper], is_new ? 1.0f : 0.0f);
      EXPECT_EQ(got[s::kGripper + 1], is_new ? 1.0f : 0.0f);
      if (first_new < 0 && is_new) first_new = i;
      EXPECT_EQ(is_new, first_new >= 0) << "m " << m << ": switched back to the old chunk at row " << i;
      const double a_old = A.row(4 + i)[d0], a_new = B.row(2 + i)[d0];
      const double toward_new = (static_cast<double>(got[d0]) - a_old) / (a_new - a_old);
      if (toward_new < 0.5 - 1e-3) {
        EXPECT_FALSE(is_new) << "m " << m << " row " << i << " w " << toward_new;
      } else if (toward_new > 0.5 + 1e-3) {
        EXPECT_TRUE(is_new) << "m " << m << " row " << i << " w " << toward_new;
      }
    }
    EXPECT_GE(first_new, 1) << "m " << m << ": the current step (row 0) must keep the old values";
    for (const auto& k : known) {
      if (k[0] == m) {
        EXPECT_EQ(first_new, k[1]) << "m " << m;
      }
    }
  }
}

TEST(Blender, ElapsedStepsIsFloorOnMicroseconds) {
  EXPECT_EQ(elapsed_steps(0, 0, 0.05), 0);
  EXPECT_EQ(elapsed_steps(0, 49'999, 0.05), 0);
  EXPECT_EQ(elapsed_steps(0, 50'000, 0.05), 1);
  EXPECT_EQ(elapsed_steps(1'000, 131'000, 0.05), 2);
  EXPECT_EQ(elapsed_steps(0, -1, 0.05), -1);  // floor, not truncation
  EXPECT_EQ(elapsed_steps(0, -50'000, 0.05), -1);
  EXPECT_EQ(elapsed_steps(0, -50'001, 0.05), -2);
}

TEST(Blender, FirstChunkDropsElapsedActionsAndAnchorsGrid) {
  ChunkBlender b(cfg());
  auto c = make_chunk(1, 1, 1'000'000);
  const int64_t t_now = 1'000'000 + 130'000;  // 130 ms inference: k = 2
  const SubmitResult r = b.submit(c.view(), t_now);
  ASSERT_TRUE(r.accepted());
  EXPECT_EQ(r.k, 2);
  EXPECT_EQ(r.m, 0);
  EXPECT_EQ(r.first_step, 2);
  EXPECT_EQ(b.grid_anchor_us(), 1'000'000);
  EXPECT_EQ(b.plan_length(), N - 2);
  StepAction a;
  b.next_action(t_now, a);
  ASSERT_TRUE(a.available);
  EXPECT_TRUE(a.new_step);
  EXPECT_EQ(a.step, 2);
  EXPECT_EQ(a.step_start_us, 1'100'000);
  expect_row(a.action.data(), c.row(2));
  b.next_action(t_now + 1'000, a);
  EXPECT_FALSE(a.new_step);  // same grid step: handed out once
  b.next_action(1'150'000, a);
  EXPECT_TRUE(a.new_step);
  EXPECT_EQ(a.step, 3);
  expect_row(a.action.data(), c.row(3));
  EXPECT_EQ(b.remaining_steps(1'150'000), N - 3);
}

TEST(Blender, BlendOverlapContinuousLinearDiscreteSwitched) {
  ChunkBlender b(cfg(10));
  auto A = make_chunk(1, 1, 0, /*loco=*/1.0f, /*grip=*/0.0f);
  ASSERT_TRUE(b.submit(A.view(), 0).accepted());
  auto B = make_chunk(2, 2, 100'000, /*loco=*/-1.0f, /*grip=*/1.0f);
  const int64_t t_now = 230'000;  // k = floor(130/50) = 2; s_now = floor(230/50) = 4
  const SubmitResult r = b.submit(B.view(), t_now);
  ASSERT_TRUE(r.accepted());
  EXPECT_EQ(r.k, 2);
  EXPECT_EQ(r.first_step, 4);
  ASSERT_EQ(r.m, 10);  // min(old 46, new 48, cap 10)
  EXPECT_EQ(b.plan_first_step(), 4);
  EXPECT_EQ(b.plan_length(), N - 2);
  EXPECT_EQ(b.grid_anchor_us(), 0);  // the grid stays on the first chunk
  const int m = r.m;
  for (int i = 0; i < m; ++i) {
    const float* got = b.plan_row(i);
    const double wn = static_cast<double>(i) / (m - 1), wo = 1.0 - wn;
    for (int d = 0; d < D; ++d) {
      if (s::is_discrete(d)) {
        const float want = (2 * i >= m - 1) ? B.row(2 + i)[d] : A.row(4 + i)[d];
        EXPECT_EQ(got[d], want) << "i " << i << " dim " << d;
      } else {
        const float want = static_cast<float>(wo * A.row(4 + i)[d] + wn * B.row(2 + i)[d]);
        EXPECT_EQ(got[d], want) << "i " << i << " dim " << d;
      }
    }
  }
  expect_row(b.plan_row(0), A.row(4));  // w_old(0) = 1: the current step is unchanged
  expect_row(b.plan_row(m - 1), B.row(2 + m - 1));
  EXPECT_EQ(b.plan_row(4)[s::kLocomotion], 1.0f);   // i = 4 < 4.5: old bins
  EXPECT_EQ(b.plan_row(5)[s::kLocomotion], -1.0f);  // i = 5: new bins
  EXPECT_EQ(b.plan_row(5)[s::kGripper], 1.0f);
  for (int i = m; i < b.plan_length(); ++i) expect_row(b.plan_row(i), B.row(2 + i));
  EXPECT_EQ(b.counters().blended, 1);
}

TEST(Blender, OverlapEdgeCases) {
  // m limited by the old remainder: old chunk nearly done.
  {
    ChunkBlender b(cfg(10));
    auto A = make_chunk(1, 1, 0);
    ASSERT_TRUE(b.submit(A.view(), 0).accepted());
    auto B = make_chunk(2, 2, 46 * P);
    const SubmitResult r = b.submit(B.view(), 46 * P + 10);  // s_now = 46: old has 46..49 = 4 left
    EXPECT_EQ(r.m, 4);
    EXPECT_EQ(r.k, 0);
  }
  // m limited by the new remainder: a chunk that is mostly elapsed.
  {
    BlenderConfig c = cfg(50);
    c.rules.max_obs_age_us = 48 * P;
    ChunkBlender b(c);
    auto A = make_chunk(1, 1, 10 * P);
    ASSERT_TRUE(b.submit(A.view(), 10 * P).accepted());
    auto B = make_chunk(2, 2, 0);
    const SubmitResult r = b.submit(B.view(), 47 * P);  // k = 47: new has 3 left; old 50 - 37 = 13
    EXPECT_EQ(r.k, 47);
    EXPECT_EQ(r.m, 3);
    EXPECT_EQ(b.plan_length(), 3);
  }
  // m == 1 (old has exactly the current step left): the new chunk is taken as is.
  {
    ChunkBlender b(cfg(10));
    auto A = make_chunk(1, 1, 0);
    ASSERT_TRUE(b.submit(A.view(), 0).accepted());
    auto B = make_chunk(2, 2, 49 * P);
    const SubmitResult r = b.submit(B.view(), 49 * P);
    EXPECT_EQ(r.m, 1);
    for (int i = 0; i < b.plan_length(); ++i) expect_row(b.plan_row(i), B.row(i));
    EXPECT_EQ(b.counters().blended, 0);
    EXPECT_EQ(b.counters().reanchored, 1);  // same grid: no re-anchor for m == 1
  }
  // max_overlap == 1 disables blending.
  {
    ChunkBlender b(cfg(1));
    auto A = make_chunk(1, 1, 0);
    ASSERT_TRUE(b.submit(A.view(), 0).accepted());
    auto B = make_chunk(2, 2, P);
    const SubmitResult r = b.submit(B.view(), 2 * P);
    EXPECT_EQ(r.m, 1);
    expect_row(b.plan_row(0), B.row(1));
  }
  // m == 2: weights 0 and 1, so the plan is old[s_now] then new[k+1].
  {
    ChunkBlender b(cfg(2));
    auto A = make_chunk(1, 1, 0, 1.0f);
    ASSERT_TRUE(b.submit(A.view(), 0).accepted());
    auto B = make_chunk(2, 2, P, -1.0f);
    const SubmitResult r = b.submit(B.view(), 2 * P);
    ASSERT_EQ(r.m, 2);
    expect_row(b.plan_row(0), A.row(2));
    expect_row(b.plan_row(1), B.row(2));
  }
  // Old plan exhausted: m == 0, the grid re-anchors on the new chunk.
  {
    ChunkBlender b(cfg(10));
    auto A = make_chunk(1, 1, 0);
    ASSERT_TRUE(b.submit(A.view(), 0).accepted());
    StepAction a;
    b.next_action(N * P + 5, a);
    EXPECT_FALSE(a.available);
    EXPECT_EQ(b.counters().exhausted, 1);
    b.next_action(N * P + 6, a);
    EXPECT_EQ(b.counters().exhausted, 1);  // counted once per plan
    auto B = make_chunk(2, 2, N * P + 1'234);
    const SubmitResult r = b.submit(B.view(), N * P + 1'234 + 60'000);
    EXPECT_EQ(r.m, 0);
    EXPECT_EQ(r.k, 1);
    EXPECT_EQ(b.grid_anchor_us(), N * P + 1'234);
    EXPECT_EQ(b.counters().reanchored, 2);
    b.next_action(N * P + 1'234 + 60'000, a);
    ASSERT_TRUE(a.available);
    EXPECT_TRUE(a.new_step);
    expect_row(a.action.data(), B.row(1));
  }
}

TEST(Blender, GridStaysFixedUnderObservationPhase) {
  ChunkBlender b(cfg(10));
  auto A = make_chunk(1, 1, 0);
  ASSERT_TRUE(b.submit(A.view(), 0).accepted());
  // The next observation is 20 ms off the grid; its action k goes to the grid step containing t_now.
  auto B = make_chunk(2, 2, 120'000);
  const SubmitResult r = b.submit(B.view(), 260'000);  // k = floor(140/50) = 2, s_now = 5
  EXPECT_EQ(r.k, 2);
  EXPECT_EQ(r.first_step, 5);
  EXPECT_EQ(b.grid_anchor_us(), 0);
  StepAction a;
  b.next_action(299'999, a);
  EXPECT_EQ(a.step, 5);
  b.next_action(300'000, a);
  EXPECT_EQ(a.step, 6);
  EXPECT_EQ(a.step_start_us, 300'000);
}

TEST(Blender, SkippedStepsCounted) {
  ChunkBlender b(cfg());
  auto A = make_chunk(1, 1, 0);
  ASSERT_TRUE(b.submit(A.view(), 0).accepted());
  StepAction a;
  b.next_action(0, a);
  b.next_action(3 * P + 1, a);  // steps 1 and 2 never returned
  EXPECT_TRUE(a.new_step);
  EXPECT_EQ(b.counters().skipped_steps, 2);
}

TEST(Blender, DiscreteValuesSnapWithinTolerance) {
  ChunkBlender b(cfg());
  auto A = make_chunk(1, 1, 0);
  A.row(0)[s::kLocomotion] = 0.9996f;
  A.row(0)[s::kGripper] = 0.0004f;
  ASSERT_TRUE(b.submit(A.view(), 0).accepted());
  EXPECT_EQ(b.plan_row(0)[s::kLocomotion], 1.0f);
  EXPECT_EQ(b.plan_row(0)[s::kGripper], 0.0f);
}

// Every rule: the right reason, its counter and only its counter, and the plan is untouched.
TEST(Blender, EveryRejectionRuleCounted) {
  ChunkBlender b(cfg());
  auto base = make_chunk(1, 10, 1'000'000);
  ASSERT_TRUE(b.submit(base.view(), 1'000'000).accepted());
  const int64_t t_now = 1'050'000;
  int64_t seq = 11;
  std::array<int64_t, kNumRejectReasons> expected{};
  auto reject = [&](RejectReason want, ChunkView v, int64_t now) {
    const int len = b.plan_length();
    const int64_t first = b.plan_first_step();
    const SubmitResult r = b.submit(v, now);
    EXPECT_EQ(r.reason, want) << reject_reason_name(want) << " got " << reject_reason_name(r.reason);
    ++expected[static_cast<int>(want)];
    for (int i = 1; i < kNumRejectReasons; ++i) {
      EXPECT_EQ(b.counters().by_reason[i], expected[i]) << reject_reason_name(static_cast<RejectReason>(i));
    }
    EXPECT_EQ(b.plan_length(), len);
    EXPECT_EQ(b.plan_first_step(), first);
    EXPECT_EQ(b.counters().last_seq, 10);
  };
  auto fresh = [&]() { return make_chunk(3, seq, 1'000'000); };

  {  // shape: steps, dim, no data
    auto c = fresh();
    reject(RejectReason::kShape, c.view(N - 1), t_now);
    reject(RejectReason::kShape, c.view(N, D - 1), t_now);
    ChunkView v = c.view();
    v.actions = nullptr;
    reject(RejectReason::kShape, v, t_now);
  }
  {  // stale: same and older seq
    auto c = make_chunk(3, 10, 1'000'000);
    reject(RejectReason::kStale, c.view(), t_now);
    c.seq = 3;
    reject(RejectReason::kStale, c.view(), t_now);
  }
  {  // future, too old
    auto c = fresh();
    c.t_obs = t_now + 10'001;
    reject(RejectReason::kFuture, c.view(), t_now);
    c.t_obs = t_now - 1'000'001;
    reject(RejectReason::kTooOld, c.view(), t_now);
  }
  {  // step period
    auto c = fresh();
    ChunkView v = c.view();
    v.step_period_s = 0.1;
    reject(RejectReason::kStepPeriod, v, t_now);
    v.step_period_s = 0.0502;
    reject(RejectReason::kStepPeriod, v, t_now);
  }
  {  // non-finite
    auto c = fresh();
    c.row(17)[3] = std::numeric_limits<float>::quiet_NaN();
    reject(RejectReason::kNonFinite, c.view(), t_now);
    c = fresh();
    c.row(49)[17] = std::numeric_limits<float>::infinity();
    reject(RejectReason::kNonFinite, c.view(), t_now);
  }
  {  // discrete
    auto c = fresh();
    c.row(5)[s::kLocomotion + 1] = 0.5f;
    reject(RejectReason::kDiscrete, c.view(), t_now);
    c = fresh();
    c.row(5)[s::kLocomotion + 2] = 2.0f;
    reject(RejectReason::kDiscrete, c.view(), t_now);
    c = fresh();
    c.row(5)[s::kGripper + 1] = -1.0f;  // a bin value, but not a gripper value
    reject(RejectReason::kDiscrete, c.view(), t_now);
  }
  {  // wrist translation: left, right; just inside passes
    auto c = fresh();
    c.row(8)[s::kLeftWrist + 0] = 0.04f;
    c.row(8)[s::kLeftWrist + 1] = 0.031f;  // norm 0.0506 > 0.05
    reject(RejectReason::kWristTranslation, c.view(), t_now);
    c = fresh();
    c.row(8)[s::kRightWrist + 2] = -0.051f;
    reject(RejectReason::kWristTranslation, c.view(), t_now);
  }
  {  // wrist rotation
    auto c = fresh();
    c.row(9)[s::kLeftWrist + 3] = 0.3f;
    c.row(9)[s::kLeftWrist + 5] = 0.2f;  // norm 0.36 > 0.35
    reject(RejectReason::kWristRotation, c.view(), t_now);
    c = fresh();
    c.row(9)[s::kRightWrist + 4] = 0.36f;
    reject(RejectReason::kWristRotation, c.view(), t_now);
  }
  {  // height
    auto c = fresh();
    c.row(0)[s::kDeltaHeight] = -0.021f;
    reject(RejectReason::kHeight, c.view(), t_now);
  }
  int64_t total = 0;
  for (int i = 1; i < kNumRejectReasons; ++i) {
    EXPECT_GT(expected[i], 0) << "rule not exercised: " << reject_reason_name(static_cast<RejectReason>(i));
    total += expected[i];
  }
  EXPECT_EQ(b.counters().rejected, total);
  EXPECT_EQ(b.counters().accepted, 1);
  EXPECT_EQ(b.counters().received, total + 1);
  // Within every bound: accepted.
  auto ok = fresh();
  ok.row(8)[s::kLeftWrist + 0] = 0.049f;
  ok.row(9)[s::kRightWrist + 4] = 0.349f;
  ok.row(0)[s::kDeltaHeight] = 0.0199f;
  EXPECT_TRUE(b.submit(ok.view(), t_now).accepted());
}

TEST(Blender, ResetForgetsPlanAndSeq) {
  ChunkBlender b(cfg());
  auto A = make_chunk(1, 5, 0);
  ASSERT_TRUE(b.submit(A.view(), 0).accepted());
  b.reset();
  EXPECT_FALSE(b.has_plan());
  StepAction a;
  b.next_action(0, a);
  EXPECT_FALSE(a.available);
  auto B = make_chunk(2, 0, 10 * P);  // a new session restarts at seq 0
  EXPECT_TRUE(b.submit(B.view(), 10 * P).accepted());
}

TEST(Blender, ConfigValidation) {
  auto bad = [](auto mutate) {
    BlenderConfig c;
    mutate(c);
    EXPECT_THROW({ ChunkBlender b(c); }, std::invalid_argument);
  };
  bad([](BlenderConfig& c) { c.max_overlap = 0; });
  bad([](BlenderConfig& c) { c.rules.chunk_length = 0; });
  bad([](BlenderConfig& c) { c.rules.step_period_s = 0.0; });
  bad([](BlenderConfig& c) { c.rules.step_period_s = 0.0500005; });
  bad([](BlenderConfig& c) { c.rules.max_wrist_translation_m = -1; });
  bad([](BlenderConfig& c) { c.rules.max_wrist_rotation_rad = std::nan(""); });
  bad([](BlenderConfig& c) { c.rules.max_delta_height_m = 0; });
  bad([](BlenderConfig& c) { c.rules.max_obs_age_us = 2'500'000; });  // = one chunk
  bad([](BlenderConfig& c) { c.rules.discrete_tolerance = 0.5; });
  try {
    BlenderConfig c;
    c.max_overlap = 0;
    ChunkBlender b(c);
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("max_overlap"), std::string::npos);
  }
}

// Random streams: invariants hold and nothing allocates after construction.
TEST(Blender, RandomStreamNoAllocationAndInvariants) {
  const char* env = std::getenv("EGO_TEST_ITERATIONS");
  const int iters = env ? std::atoi(env) : 2000;
  std::mt19937_64 rng(1234);
  std::uniform_real_distribution<float> u(-0.01f, 0.01f);
  std::uniform_int_distribution<int> bin(-1, 1), lat(0, 200'000), gap(20'000, 300'000);
  std::vector<TestChunk> pool(8);
  for (auto& c : pool) {
    for (int i = 0; i < N; ++i) {
      float* r = c.row(i);
      for (int d = 0; d < D; ++d) r[d] = s::is_discrete(d) ? 0.0f : u(rng);
      for (int d = 0; d < 3; ++d) r[s::kLocomotion + d] = static_cast<float>(bin(rng));
      r[s::kGripper] = static_cast<float>(bin(rng) > 0);
      r[s::kGripper + 1] = static_cast<float>(bin(rng) < 0);
    }
  }
  ChunkBlender b(cfg(10));
  int64_t t = 0, seq = 0;
  StepAction a;
  const long before = g_allocations.load();
  for (int it = 0; it < iters; ++it) {
    TestChunk& c = pool[static_cast<size_t>(it) % pool.size()];
    c.seq = ++seq;
    c.t_obs = t;
    const int64_t t_arrive = t + lat(rng);
    // run the loop until the chunk arrives
    for (int64_t tt = t; tt < t_arrive; tt += 2'000) b.next_action(tt, a);
    const SubmitResult r = b.submit(c.view(), t_arrive);
    ASSERT_TRUE(r.accepted());
    ASSERT_GE(r.m, 0);
    ASSERT_LE(r.m, 10);
    ASSERT_EQ(b.plan_length(), N - r.k);
    for (int i = 0; i < b.plan_length(); ++i) {
      const float* row = b.plan_row(i);
      for (int d = s::kLocomotion; d < s::kLocomotion + 3; ++d) ASSERT_TRUE(row[d] == -1 || row[d] == 0 || row[d] == 1);
      for (int d = s::kGripper; d < s::kGripper + 2; ++d) ASSERT_TRUE(row[d] == 0 || row[d] == 1);
      for (int d = 0; d < D; ++d) ASSERT_TRUE(std::isfinite(row[d]));
    }
    b.next_action(t_arrive, a);
    ASSERT_TRUE(a.available);
    t = t_arrive + gap(rng);
  }
  EXPECT_EQ(g_allocations.load() - before, 0) << "allocation after construction";
}

// Review: a first chunk stamped slightly ahead of t_now (clock skew, accepted within the future
// tolerance) used to anchor the grid at t_obs, so t_now fell before the plan: next_action said
// "no plan" and the controller went straight to HOLD. The plan must cover t_now.
TEST(Blender, FirstChunkFromTheNearFutureCoversTNow) {
  ChunkBlender b(cfg());
  const int64_t t_now = 1'000'000;
  const TestChunk c = make_chunk(1, 1, t_now + 3'000);  // 3 ms ahead (tolerance 10 ms)
  const SubmitResult r = b.submit(c.view(), t_now);
  ASSERT_TRUE(r.accepted());
  EXPECT_EQ(r.k, -1);  // floor(-3 ms / 50 ms)
  StepAction sa;
  b.next_action(t_now, sa);
  ASSERT_TRUE(sa.available) << "a just-accepted chunk must give an action at t_now";
  EXPECT_TRUE(sa.new_step);
  expect_row(sa.action.data(), c.a.data());  // action 0 first: nothing of it elapsed
  EXPECT_EQ(b.remaining_steps(t_now), N);
  b.next_action(t_now + P, sa);
  ASSERT_TRUE(sa.available);
  expect_row(sa.action.data(), c.a.data() + D);
}

// Review: t_obs comes off the wire as any int64; the age test computed t_now - t_obs with signed
// overflow (UB; with wrap-around INT64_MIN looked like a chunk from the future). Saturating now.
TEST(Blender, ExtremeObservationTimesAreRejectedWithoutOverflow) {
  ChunkBlender b(cfg());
  const int64_t t_now = 1'000'000;
  TestChunk c = make_chunk(1, 1, std::numeric_limits<int64_t>::min());
  EXPECT_EQ(b.submit(c.view(), t_now).reason, RejectReason::kTooOld);
  c.t_obs = std::numeric_limits<int64_t>::max();
  EXPECT_EQ(b.submit(c.view(), t_now).reason, RejectReason::kFuture);
  c.t_obs = -1'000'000'000'000'000'000;
  EXPECT_EQ(b.submit(c.view(), std::numeric_limits<int64_t>::max() - 5).reason, RejectReason::kTooOld);
  EXPECT_EQ(b.submit(c.view(), std::numeric_limits<int64_t>::min() + 5).reason, RejectReason::kFuture);
  EXPECT_EQ(saturating_sub(std::numeric_limits<int64_t>::max(), -1), std::numeric_limits<int64_t>::max());
  EXPECT_EQ(saturating_sub(std::numeric_limits<int64_t>::min(), 1), std::numeric_limits<int64_t>::min());
  EXPECT_EQ(elapsed_steps(std::numeric_limits<int64_t>::min(), 0, 0.05), std::numeric_limits<int64_t>::max() / P);
  EXPECT_EQ(b.counters().accepted, 0);
}
