#pragma once
// Group normalisation fused with what follows it in the VLA's vision net
// (python/egohumanoid/learn/model.py): the residual add, the ReLU and the FiLM of the stage's end,
// forward and backward, on channels-last float32 activations x[n][p][c] (n < batch, p < hw
// pixels, c < channels), the groups being `groups` runs of channels / groups consecutive channels
// (as torch's GroupNorm):
//
//   z = relu?( (x - mean[n, g]) * rstd[n, g] * gamma[c] + beta[c] + residual? )
//   y = z * scale[n, c] + shift[n, c]        (FiLM; without it y = z)
//
// One sample at a time: its statistics (sums in double), then one fused pass that writes y, so a
// sample's activations are read twice and the second read mostly hits the cache; the backward
// likewise. torch runs the same maths as separate kernels (group_norm, add, relu, mul, add and
// their backward), each a full pass over the activations; the two agree to float rounding
// (tests/python/learn/test_learn_kernels.py, tests/cpp/test_group_norm.cpp).

#include <cstdint>

namespace egohumanoid::learn {

struct GroupNormShape {
  std::int64_t batch = 0;
  std::int64_t hw = 0;        // pixels per sample
  std::int64_t channels = 0;  // a multiple of groups
  std::int64_t groups = 0;
};

struct GroupNormForward {
  const float* x = nullptr;
  const float* residual = nullptr;  // null: no add
  const float* gamma = nullptr;     // channels
  const float* beta = nullptr;      // channels
  const float* scale = nullptr;     // batch * channels, null: no FiLM (then shift is ignored)
  const float* shift = nullptr;     // batch * channels
  float eps = 1e-5f;
  bool relu = false;
  float* y = nullptr;     // batch * hw * channels
  float* z = nullptr;     // with FiLM: the output before it (the backward's ReLU mask); else unused
  float* mean = nullptr;  // batch * groups
  float* rstd = nullptr;  // batch * groups
};

void group_norm_forward(const GroupNormShape& s, const GroupNormForward& f);

struct GroupNormBackward {
  const float* gy = nullptr;     // the gradient of y
  const float* x = nullptr;      // the forward's input
  const float* z = nullptr;      // the forward's z (y without FiLM)
  const float* scale = nullptr;  // the forward's FiLM scale, null: none
  const float* mean = nullptr;
  const float* rstd = nullptr;
  const float* gamma = nullptr;
  bool relu = false;
  float* gx = nullptr;         // the gradient of x
  float* gresidual = nullptr;  // the gradient of the residual, null when the forward had none
  float* dgamma = nullptr;     // channels, overwritten
  float* dbeta = nullptr;      // channels, overwritten
  float* dscale = nullptr;     // batch * channels with FiLM, overwritten
  float* dshift = nullptr;     // batch * channels with FiLM, overwritten
};

void group_norm_backward(const GroupNormShape& s, const GroupNormBackward& b);

}  // namespace egohumanoid::learn
