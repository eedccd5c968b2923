// Per-block means of independent renders and their standard errors, for z-tests between
// estimators that must converge to the same image.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <vector>

#include "core/image.h"

namespace lr::test {

struct BlockStats {
  std::vector<double> mean, stderr_;
};

// Per block of block_px^2 pixels (row-major over the blocks): the mean over `seeds` renders
// render(seed_base + i) of the block's mean value (RGB averaged), and its standard error
// from the spread between the renders.
inline BlockStats render_blocks(int seeds, uint64_t seed_base, int block_px,
                                const std::function<ImageRgb(uint64_t seed)>& render) {
  std::vector<double> sum, sum2;
  int blocks_x = 0;
  for (int i = 0; i < seeds; ++i) {
    const ImageRgb image = render(seed_base + uint64_t(i));
    blocks_x = image.width / block_px;
    const int blocks = blocks_x * (image.height / block_px);
    sum.resize(size_t(blocks));
    sum2.resize(size_t(blocks));
    std::vector<double> block(static_cast<size_t>(blocks));
    for (int y = 0; y < image.height / block_px * block_px; ++y)
      for (int x = 0; x < blocks_x * block_px; ++x) {
        const Rgb& p = image.at(x, y);
        block[size_t((y / block_px) * blocks_x + x / block_px)] += (p.x + p.y + p.z) / 3.0 / (block_px * block_px);
      }
    for (size_t b = 0; b < block.size(); ++b) {
      sum[b] += block[b];
      sum2[b] += block[b] * block[b];
    }
  }
  BlockStats out;
  for (size_t b = 0; b < sum.size(); ++b) {
    const double m = sum[b] / seeds;
    const double var = (sum2[b] / seeds - m * m) * seeds / (seeds - 1);
    out.mean.push_back(m);
    out.stderr_.push_back(std::sqrt(std::max(0.0, var) / seeds));
  }
  return out;
}

// (a - c) / the standard error of the difference, for block b.
inline double block_z(const BlockStats& a, const BlockStats& c, size_t b) {
  return (a.mean[b] - c.mean[b]) / std::sqrt(a.stderr_[b] * a.stderr_[b] + c.stderr_[b] * c.stderr_[b] + 1e-30);
}

}  // namespace lr::test
