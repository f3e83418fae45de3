// Test helper: an action chunk as a policy would send it, every action zero (hold the wrists, no
// walking, grippers open) unless the test fills some in.
#pragma once

#include <cstdint>

#include "egohumanoid/action_spec.hpp"
#include "loop/messages.hpp"

namespace egohumanoid::test_support {

inline ChunkMessage zero_chunk(int64_t seq, int64_t t_obs_us) {
  ChunkMessage c;
  c.seq = seq;
  c.obs_timestamp_us = t_obs_us;
  c.publish_timestamp_us = t_obs_us;
  c.step_period_s = static_cast<float>(spec::kStepPeriodS);
  c.num_steps = spec::kChunkLength;
  c.action_dim = spec::kActionDim;
  return c;
}

}  // namespace egohumanoid::test_support
