// Compares two linear images of the same size (issue 4 benchmark, scripts/bench-pupil):
// `exr_compare IMAGE REFERENCE [block_px]` prints one JSON object with
//  - rmse: sqrt of the mean over pixels and RGB channels of (image - reference)^2;
//  - mean_image, mean_reference: the mean over pixels and channels;
//  - z_mean: the mean difference over its standard error, the error from the spread of the
//    per-pixel differences (pixels are independent estimates), a test for bias between them;
//  - blocks, max_abs_z_block, blocks_over_4: the same z per block of block_px^2 pixels;
//  - black_mismatch_blocks: blocks that are all zero in one image and not in the other.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <string>

#include "io/image_io.h"

namespace {

struct Moments {
  double n = 0, sum = 0, sum2 = 0;
  void add(double d) {
    n += 1;
    sum += d;
    sum2 += d * d;
  }
  // Mean over its standard error (0 when there is no spread: identical or all-zero regions).
  double z() const {
    if (n < 2) return 0;
    const double mean = sum / n, var = std::max(0.0, (sum2 / n - mean * mean) * n / (n - 1));
    return var > 0 ? mean / std::sqrt(var / n) : 0;
  }
};

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3 || argc > 4) {
    std::fprintf(stderr, "usage: exr_compare IMAGE REFERENCE [block_px]\n");
    return 2;
  }
  try {
    const lr::LoadedImage a = lr::read_image(argv[1]), b = lr::read_image(argv[2]);
    const int block = argc == 4 ? std::stoi(argv[3]) : 8;
    if (a.width != b.width || a.height != b.height || a.channels < 3 || b.channels < 3 || block < 1) {
      std::fprintf(stderr, "exr_compare: %s and %s differ in size or have fewer than 3 channels\n", argv[1], argv[2]);
      return 2;
    }
    const int bx_count = (a.width + block - 1) / block, by_count = (a.height + block - 1) / block;
    Moments all;
    double sum_sq = 0, sum_a = 0, sum_b = 0;
    double max_abs_z = 0;
    int over_4 = 0, black_mismatch = 0;
    for (int by = 0; by < by_count; ++by)
      for (int bx = 0; bx < bx_count; ++bx) {
        Moments m;
        bool lit_a = false, lit_b = false;
        for (int y = by * block; y < std::min(a.height, (by + 1) * block); ++y)
          for (int x = bx * block; x < std::min(a.width, (bx + 1) * block); ++x) {
            double pa = 0, pb = 0;
            for (int c = 0; c < 3; ++c) {
              const float va = a.pixels[(size_t(y) * size_t(a.width) + size_t(x)) * size_t(a.channels) + size_t(c)];
              const float vb = b.pixels[(size_t(y) * size_t(b.width) + size_t(x)) * size_t(b.channels) + size_t(c)];
              sum_sq += (double(va) - vb) * (double(va) - vb);
              pa += va / 3.0;
              pb += vb / 3.0;
            }
            lit_a = lit_a || pa > 0;
            lit_b = lit_b || pb > 0;
            sum_a += pa;
            sum_b += pb;
            m.add(pa - pb);
            all.add(pa - pb);
          }
        const double z = m.z();
        max_abs_z = std::max(max_abs_z, std::abs(z));
        if (std::abs(z) > 4) ++over_4;
        if (lit_a != lit_b) ++black_mismatch;
      }
    const double pixels = double(a.width) * a.height;
    std::printf(
        "{\"rmse\": %.9g, \"mean_image\": %.9g, \"mean_reference\": %.9g, \"z_mean\": %.4f, \"blocks\": %d, "
        "\"max_abs_z_block\": %.4f, \"blocks_over_4\": %d, \"black_mismatch_blocks\": %d}\n",
        std::sqrt(sum_sq / (3 * pixels)), sum_a / pixels, sum_b / pixels, all.z(), bx_count * by_count, max_abs_z,
        over_4, black_mismatch);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "exr_compare: %s\n", e.what());
    return 2;
  }
  return 0;
}
