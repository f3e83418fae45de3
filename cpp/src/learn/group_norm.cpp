// Fused group normalisation (egohumanoid/group_norm.hpp). The inner loops run over the channels of
// one pixel (contiguous); each per-sample pass is compiled for AVX-512, AVX2 and plain x86-64 and
// the loader picks the best the CPU has (GCC's target_clones), as the project is not built with
// -march=native.

#include "egohumanoid/group_norm.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace egohumanoid::learn {

namespace {

#define EGO_CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))

// Per-channel sums of x and x^2 over one sample's pixels.
EGO_CLONES void channel_sums(const float* x, std::int64_t hw, std::int64_t c, double* s1, double* s2) {
  std::fill(s1, s1 + c, 0.0);
  std::fill(s2, s2 + c, 0.0);
  for (std::int64_t p = 0; p < hw; ++p) {
    const float* xp = x + p * c;
    for (std::int64_t k = 0; k < c; ++k) {
      const double v = xp[k];
      s1[k] += v;
      s2[k] += v * v;
    }
  }
}

// One sample: z = relu?(x * a + b + r?) (a, b per channel), y = z * fs + ft with FiLM (fs non-null;
// then z is stored too), else y = z.
EGO_CLONES void affine(const float* x, const float* r, const float* a, const float* b, const float* fs, const float* ft,
                       std::int64_t hw, std::int64_t c, bool relu, float* y, float* z) {
  for (std::int64_t p = 0; p < hw; ++p) {
    const float* xp = x + p * c;
    const float* rp = r != nullptr ? r + p * c : nullptr;
    float* yp = y + p * c;
    float* zp = fs != nullptr ? z + p * c : nullptr;
    if (rp != nullptr) {
      for (std::int64_t k = 0; k < c; ++k) yp[k] = xp[k] * a[k] + b[k] + rp[k];
    } else {
      for (std::int64_t k = 0; k < c; ++k) yp[k] = xp[k] * a[k] + b[k];
    }
    if (relu) {
      for (std::int64_t k = 0; k < c; ++k) yp[k] = yp[k] > 0.0f ? yp[k] : 0.0f;
    }
    if (zp != nullptr) {
      for (std::int64_t k = 0; k < c; ++k) {
        zp[k] = yp[k];
        yp[k] = yp[k] * fs[k] + ft[k];
      }
    }
  }
}

// One sample, first backward pass: g = gy (* fs with FiLM), through the ReLU (mask z > 0);
// per-channel sums of g * x and g (ds, db) and, with FiLM, of gy * z and gy (dfs, dft); with gr,
// g is also written there (the residual's gradient).
EGO_CLONES void grad_sums(const float* gy, const float* x, const float* z, const float* fs, std::int64_t hw,
                          std::int64_t c, bool relu, float* gr, double* ds, double* db, double* dfs, double* dft,
                          float* g) {
  for (std::int64_t p = 0; p < hw; ++p) {
    const float* gp = gy + p * c;
    const float* xp = x + p * c;
    const float* zp = z + p * c;
    if (fs != nullptr) {
      for (std::int64_t k = 0; k < c; ++k) {
        dfs[k] += static_cast<double>(gp[k]) * zp[k];
        dft[k] += gp[k];
        g[k] = gp[k] * fs[k];
      }
    } else {
      for (std::int64_t k = 0; k < c; ++k) g[k] = gp[k];
    }
    if (relu) {
      for (std::int64_t k = 0; k < c; ++k) g[k] = zp[k] > 0.0f ? g[k] : 0.0f;
    }
    if (gr != nullptr) {
      float* rp = gr + p * c;
      for (std::int64_t k = 0; k < c; ++k) rp[k] = g[k];
    }
    for (std::int64_t k = 0; k < c; ++k) {
      ds[k] += static_cast<double>(g[k]) * xp[k];
      db[k] += g[k];
    }
  }
}

// One sample, second backward pass: gx = a * g + c2 * x + c3 (per channel a, c2, c3), g read from
// gmasked (the residual's gradient) or recomputed from gy, fs and z.
EGO_CLONES void grad_input(const float* gy, const float* gmasked, const float* x, const float* z, const float* fs,
                           const float* a, const float* c2, const float* c3, std::int64_t hw, std::int64_t c, bool relu,
                           float* gx, float* g) {
  for (std::int64_t p = 0; p < hw; ++p) {
    const float* xp = x + p * c;
    float* op = gx + p * c;
    const float* gp;
    if (gmasked != nullptr) {
      gp = gmasked + p * c;
    } else {
      const float* yp = gy + p * c;
      const float* zp = z + p * c;
      if (fs != nullptr) {
        for (std::int64_t k = 0; k < c; ++k) g[k] = yp[k] * fs[k];
      } else {
        for (std::int64_t k = 0; k < c; ++k) g[k] = yp[k];
      }
      if (relu) {
        for (std::int64_t k = 0; k < c; ++k) g[k] = zp[k] > 0.0f ? g[k] : 0.0f;
      }
      gp = g;
    }
    for (std::int64_t k = 0; k < c; ++k) op[k] = a[k] * gp[k] + c2[k] * xp[k] + c3[k];
  }
}

}  // namespace

void group_norm_forward(const GroupNormShape& s, const GroupNormForward& f) {
  const std::int64_t c = s.channels, d = s.channels / s.groups, per = s.hw * s.channels;
  const double count = static_cast<double>(s.hw * d);
  std::vector<double> s1(c), s2(c);
  std::vector<float> a(c), b(c);
  for (std::int64_t n = 0; n < s.batch; ++n) {
    const float* xn = f.x + n * per;
    channel_sums(xn, s.hw, c, s1.data(), s2.data());
    for (std::int64_t g = 0; g < s.groups; ++g) {
      double m = 0.0, q = 0.0;
      for (std::int64_t k = g * d; k < (g + 1) * d; ++k) {
        m += s1[k];
        q += s2[k];
      }
      m /= count;
      const double var = std::max(q / count - m * m, 0.0);
      const double rs = 1.0 / std::sqrt(var + static_cast<double>(f.eps));
      f.mean[n * s.groups + g] = static_cast<float>(m);
      f.rstd[n * s.groups + g] = static_cast<float>(rs);
      for (std::int64_t k = g * d; k < (g + 1) * d; ++k) {
        a[k] = static_cast<float>(rs * f.gamma[k]);
        b[k] = static_cast<float>(f.beta[k] - m * rs * f.gamma[k]);
      }
    }
    const bool film = f.scale != nullptr;
    affine(xn, f.residual != nullptr ? f.residual + n * per : nullptr, a.data(), b.data(),
           film ? f.scale + n * c : nullptr, film ? f.shift + n * c : nullptr, s.hw, c, f.relu, f.y + n * per,
           film ? f.z + n * per : nullptr);
  }
}

void group_norm_backward(const GroupNormShape& s, const GroupNormBackward& b) {
  const std::int64_t c = s.channels, d = s.channels / s.groups, per = s.hw * s.channels;
  const double count = static_cast<double>(s.hw * d);
  const bool film = b.scale != nullptr;
  std::vector<double> ds(c), db(c), dfs(c), dft(c), dg(c, 0.0), dbt(c, 0.0);
  std::vector<float> a(c), c2v(c), c3v(c), g(c);
  for (std::int64_t n = 0; n < s.batch; ++n) {
    const float* gyn = b.gy + n * per;
    const float* xn = b.x + n * per;
    const float* zn = b.z + n * per;
    const float* fs = film ? b.scale + n * c : nullptr;
    float* grn = b.gresidual != nullptr ? b.gresidual + n * per : nullptr;
    std::fill(ds.begin(), ds.end(), 0.0);
    std::fill(db.begin(), db.end(), 0.0);
    std::fill(dfs.begin(), dfs.end(), 0.0);
    std::fill(dft.begin(), dft.end(), 0.0);
    grad_sums(gyn, xn, zn, fs, s.hw, c, b.relu, grn, ds.data(), db.data(), dfs.data(), dft.data(), g.data());
    if (film) {
      for (std::int64_t k = 0; k < c; ++k) {
        b.dscale[n * c + k] = static_cast<float>(dfs[k]);
        b.dshift[n * c + k] = static_cast<float>(dft[k]);
      }
    }
    for (std::int64_t gi = 0; gi < s.groups; ++gi) {
      const double m = b.mean[n * s.groups + gi], rs = b.rstd[n * s.groups + gi];
      double dsg = 0.0, dbg = 0.0;
      for (std::int64_t k = gi * d; k < (gi + 1) * d; ++k) {
        dsg += ds[k] * b.gamma[k];
        dbg += db[k] * b.gamma[k];
        dg[k] += (ds[k] - db[k] * m) * rs;
        dbt[k] += db[k];
      }
      // d loss / d x = rstd * gamma * g + c2 * x + c3: the terms through the group's mean and variance
      const double c2 = (dbg * m - dsg) * rs * rs * rs / count;
      const double c3 = -c2 * m - dbg * rs / count;
      for (std::int64_t k = gi * d; k < (gi + 1) * d; ++k) {
        a[k] = static_cast<float>(rs * b.gamma[k]);
        c2v[k] = static_cast<float>(c2);
        c3v[k] = static_cast<float>(c3);
      }
    }
    grad_input(gyn, grn, xn, zn, fs, a.data(), c2v.data(), c3v.data(), s.hw, c, b.relu, b.gx + n * per, g.data());
  }
  for (std::int64_t k = 0; k < c; ++k) {
    b.dgamma[k] = static_cast<float>(dg[k]);
    b.dbeta[k] = static_cast<float>(dbt[k]);
  }
}

}  // namespace egohumanoid::learn
