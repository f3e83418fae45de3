// The fused group normalisation (egohumanoid/group_norm.hpp): the forward against a plain double
// implementation of the same maths, every gradient against central differences of it.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "egohumanoid/group_norm.hpp"

using egohumanoid::learn::group_norm_backward;
using egohumanoid::learn::group_norm_forward;
using egohumanoid::learn::GroupNormBackward;
using egohumanoid::learn::GroupNormForward;
using egohumanoid::learn::GroupNormShape;

namespace {

struct Case {
  bool residual, relu, film;
};

struct Inputs {
  std::vector<double> x, r, gamma, beta, scale, shift;
};

// y = relu?(gn(x) + r?) * scale + shift, in double, channels-last.
std::vector<double> reference(const GroupNormShape& s, const Inputs& in, const Case& c, double eps) {
  const std::int64_t ch = s.channels, d = ch / s.groups;
  std::vector<double> y(in.x.size());
  for (std::int64_t n = 0; n < s.batch; ++n) {
    for (std::int64_t g = 0; g < s.groups; ++g) {
      double m = 0, q = 0;
      for (std::int64_t p = 0; p < s.hw; ++p)
        for (std::int64_t k = g * d; k < (g + 1) * d; ++k) m += in.x[(n * s.hw + p) * ch + k];
      m /= static_cast<double>(s.hw * d);
      for (std::int64_t p = 0; p < s.hw; ++p)
        for (std::int64_t k = g * d; k < (g + 1) * d; ++k) {
          const double v = in.x[(n * s.hw + p) * ch + k] - m;
          q += v * v;
        }
      const double rs = 1.0 / std::sqrt(q / static_cast<double>(s.hw * d) + eps);
      for (std::int64_t p = 0; p < s.hw; ++p)
        for (std::int64_t k = g * d; k < (g + 1) * d; ++k) {
          const std::int64_t i = (n * s.hw + p) * ch + k;
          double v = (in.x[i] - m) * rs * in.gamma[k] + in.beta[k];
          if (c.residual) v += in.r[i];
          if (c.relu) v = std::max(v, 0.0);
          if (c.film) v = v * in.scale[n * ch + k] + in.shift[n * ch + k];
          y[i] = v;
        }
    }
  }
  return y;
}

std::vector<float> f32(const std::vector<double>& v) { return {v.begin(), v.end()}; }

class GroupNormTest : public ::testing::TestWithParam<Case> {};

TEST_P(GroupNormTest, ForwardAndGradientsMatchTheDoubleReference) {
  const Case c = GetParam();
  const GroupNormShape s{2, 6, 8, 4};
  const std::int64_t n = s.batch * s.hw * s.channels, nc = s.batch * s.channels;
  const double eps = 1e-5;
  std::mt19937 rng(7);
  std::normal_distribution<double> nd(0.0, 1.0);
  auto draw = [&](std::int64_t k, double mean, double sd) {
    std::vector<double> v(static_cast<std::size_t>(k));
    for (auto& e : v) e = mean + sd * nd(rng);
    return v;
  };
  Inputs in{draw(n, 0.3, 2.0),          draw(n, 0.0, 1.0),  draw(s.channels, 1.0, 0.2),
            draw(s.channels, 0.0, 0.3), draw(nc, 1.0, 0.3), draw(nc, 0.0, 0.3)};
  const std::vector<double> gy = draw(n, 0.0, 1.0);

  // forward in float
  const auto x = f32(in.x), r = f32(in.r), gamma = f32(in.gamma), beta = f32(in.beta), scale = f32(in.scale),
             shift = f32(in.shift);
  std::vector<float> y(n), z(n), mean(s.batch * s.groups), rstd(s.batch * s.groups);
  GroupNormForward f;
  f.x = x.data();
  f.residual = c.residual ? r.data() : nullptr;
  f.gamma = gamma.data();
  f.beta = beta.data();
  f.scale = c.film ? scale.data() : nullptr;
  f.shift = c.film ? shift.data() : nullptr;
  f.eps = static_cast<float>(eps);
  f.relu = c.relu;
  f.y = y.data();
  f.z = z.data();
  f.mean = mean.data();
  f.rstd = rstd.data();
  group_norm_forward(s, f);
  const std::vector<double> want = reference(s, in, c, eps);
  for (std::int64_t i = 0; i < n; ++i) EXPECT_NEAR(y[i], want[i], 1e-5 * (1.0 + std::abs(want[i]))) << i;

  // backward in float
  const auto gyf = f32(gy);
  std::vector<float> gx(n), gr(n), dgamma(s.channels), dbeta(s.channels), dscale(nc), dshift(nc);
  GroupNormBackward b;
  b.gy = gyf.data();
  b.x = x.data();
  b.z = c.film ? z.data() : y.data();
  b.scale = c.film ? scale.data() : nullptr;
  b.mean = mean.data();
  b.rstd = rstd.data();
  b.gamma = gamma.data();
  b.relu = c.relu;
  b.gx = gx.data();
  b.gresidual = c.residual ? gr.data() : nullptr;
  b.dgamma = dgamma.data();
  b.dbeta = dbeta.data();
  b.dscale = dscale.data();
  b.dshift = dshift.data();
  group_norm_backward(s, b);

  // central differences of L = sum(gy * y) in double
  auto loss = [&](const Inputs& v) {
    const auto yy = reference(s, v, c, eps);
    double l = 0;
    for (std::int64_t i = 0; i < n; ++i) l += gy[i] * yy[i];
    return l;
  };
  auto check = [&](std::vector<double> Inputs::*field, const std::vector<float>& got, const char* name) {
    const double h = 1e-6;
    for (std::size_t i = 0; i < got.size(); ++i) {
      Inputs up = in, dn = in;
      (up.*field)[i] += h;
      (dn.*field)[i] -= h;
      const double fd = (loss(up) - loss(dn)) / (2 * h);
      EXPECT_NEAR(got[i], fd, 2e-4 * (1.0 + std::abs(fd))) << name << "[" << i << "]";
    }
  };
  check(&Inputs::x, gx, "gx");
  check(&Inputs::gamma, dgamma, "dgamma");
  check(&Inputs::beta, dbeta, "dbeta");
  if (c.residual) check(&Inputs::r, gr, "gresidual");
  if (c.film) {
    check(&Inputs::scale, dscale, "dscale");
    check(&Inputs::shift, dshift, "dshift");
  }
}

INSTANTIATE_TEST_SUITE_P(Variants, GroupNormTest,
                         ::testing::Values(Case{false, false, false}, Case{false, true, false}, Case{true, true, false},
                                           Case{true, true, true}, Case{false, false, true}));

}  // namespace
