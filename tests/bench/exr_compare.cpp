// Compares two linear images of the same size (issue 4 benchmark, scripts/bench-pupil):
// `exr_compare IMAGE REFERENCE [block_px]` prints one JSON object with
//  - rmse: sqrt of the mean over pixels and RGB channels of (image - reference)^2, and
//    rmse_r, rmse_g, rmse_b per channel (colour noise: the spectral camera, issue 9);
//  - mean_image, mean_reference: the mean over pixels and channels, and mean_image_rgb,
//    mean_reference_rgb per channel (another renderer's colour: scripts/bench-pbrt);
//  - z_mean: the mean difference over its standard error, the error from the spread of the
//    per-pixel differences (pixels are independent estimates), a test for bias between them;
//  - blocks, max_abs_z_block, blocks_over_4: the same z per block of block_px^2 pixels;
//  - black_mismatch_blocks: blocks that are all zero in one image while the other's block
//    mean is above 1e-3 of its image mean (a visible region: the ring artifact of pbrt-v3
//    #162); black_in_image_blocks: of those, the ones black in IMAGE (the rest are black in
//    REFERENCE); faint_mismatch_blocks: the same below that level (slivers of light, e.g. at
//    a fisheye's image-circle edge, that the noisier mode can miss by chance);
//  - fireflies_image, fireflies_reference: pixels brighter (mean of RGB) than 3 times the
//    median of their 5x5 neighbourhood (clipped at the border) and than 1e-3 of the image
//    mean (so that specks of a black region do not count as fireflies of nothing);
//    fireflies_excess: those of IMAGE at pixels that are not fireflies of REFERENCE (a
//    converged reference's own are features, e.g. a lamp's small reflection, not noise),
//    and fireflies_excess_bright: of those, the ones brighter than IMAGE's mean (the
//    count's 3x-the-median rule also takes faint noise in nearly black regions), and
//    fireflies_noise: of the excess, the ones more than twice REFERENCE's value at the pixel
//    (noise: a pixel of a feature near the 3x threshold, a shadow's edge or a crevice, flips
//    into the count with an error of a few per cent, which is not a firefly).
// With a fourth argument MASK (an image of the same size): rmse_off_mask and
// mean_reference_off_mask over the pixels where MASK is black in every channel, and their
// count (the ghosts of a lamp: MASK the render without lens reflections, issue 26).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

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
  if (argc < 3 || argc > 5) {
    std::fprintf(stderr, "usage: exr_compare IMAGE REFERENCE [block_px [MASK]]\n");
    return 2;
  }
  try {
    const lr::LoadedImage a = lr::read_image(argv[1]), b = lr::read_image(argv[2]);
    const int block = argc >= 4 ? std::stoi(argv[3]) : 8;
    if (a.width != b.width || a.height != b.height || a.channels < 3 || b.channels < 3 || block < 1) {
      std::fprintf(stderr, "exr_compare: %s and %s differ in size or have fewer than 3 channels\n", argv[1], argv[2]);
      return 2;
    }
    const int bx_count = (a.width + block - 1) / block, by_count = (a.height + block - 1) / block;
    auto pixel = [](const lr::LoadedImage& im, int x, int y) {
      const size_t i = (size_t(y) * size_t(im.width) + size_t(x)) * size_t(im.channels);
      return (double(im.pixels[i]) + im.pixels[i + 1] + im.pixels[i + 2]) / 3.0;
    };
    double sum_a = 0, sum_b = 0, channel_a[3] = {0, 0, 0}, channel_b[3] = {0, 0, 0};
    for (int y = 0; y < a.height; ++y)
      for (int x = 0; x < a.width; ++x) {
        sum_a += pixel(a, x, y);
        sum_b += pixel(b, x, y);
        for (int c = 0; c < 3; ++c) {
          channel_a[c] += a.pixels[(size_t(y) * size_t(a.width) + size_t(x)) * size_t(a.channels) + size_t(c)];
          channel_b[c] += b.pixels[(size_t(y) * size_t(b.width) + size_t(x)) * size_t(b.channels) + size_t(c)];
        }
      }
    const double pixels = double(a.width) * a.height, mean_a = sum_a / pixels, mean_b = sum_b / pixels;
    constexpr double kVisible = 1e-3;  // of the image mean
    Moments all;
    double sum_sq = 0, sum_sq_channel[3] = {0, 0, 0};
    double max_abs_z = 0;
    int over_4 = 0, black_mismatch = 0, black_in_image = 0, faint_mismatch = 0;
    for (int by = 0; by < by_count; ++by)
      for (int bx = 0; bx < bx_count; ++bx) {
        Moments m;
        bool lit_a = false, lit_b = false;
        double block_a = 0, block_b = 0;
        for (int y = by * block; y < std::min(a.height, (by + 1) * block); ++y)
          for (int x = bx * block; x < std::min(a.width, (bx + 1) * block); ++x) {
            for (int c = 0; c < 3; ++c) {
              const float va = a.pixels[(size_t(y) * size_t(a.width) + size_t(x)) * size_t(a.channels) + size_t(c)];
              const float vb = b.pixels[(size_t(y) * size_t(b.width) + size_t(x)) * size_t(b.channels) + size_t(c)];
              sum_sq += (double(va) - vb) * (double(va) - vb);
              sum_sq_channel[c] += (double(va) - vb) * (double(va) - vb);
            }
            const double pa = pixel(a, x, y), pb = pixel(b, x, y);
            lit_a = lit_a || pa > 0;
            lit_b = lit_b || pb > 0;
            block_a += pa;
            block_b += pb;
            m.add(pa - pb);
            all.add(pa - pb);
          }
        const double z = m.z();
        max_abs_z = std::max(max_abs_z, std::abs(z));
        if (std::abs(z) > 4) ++over_4;
        if (lit_a != lit_b) {
          const bool visible = lit_a ? block_a / m.n > kVisible * mean_a : block_b / m.n > kVisible * mean_b;
          if (!visible) {
            ++faint_mismatch;
          } else {
            ++black_mismatch;
            if (!lit_a) ++black_in_image;
          }
        }
      }
    // Off the mask: the pixels where it is black.
    double off_sq = 0, off_ref = 0, off_count = 0;
    if (argc == 5) {
      const lr::LoadedImage mask = lr::read_image(argv[4]);
      if (mask.width != a.width || mask.height != a.height || mask.channels < 3) {
        std::fprintf(stderr, "exr_compare: the mask %s differs in size from %s\n", argv[4], argv[1]);
        return 2;
      }
      for (int y = 0; y < a.height; ++y)
        for (int x = 0; x < a.width; ++x) {
          const size_t m = (size_t(y) * size_t(mask.width) + size_t(x)) * size_t(mask.channels);
          if (mask.pixels[m] != 0 || mask.pixels[m + 1] != 0 || mask.pixels[m + 2] != 0) continue;
          off_count += 1;
          off_ref += pixel(b, x, y);
          for (int c = 0; c < 3; ++c) {
            const double d = double(a.pixels[(size_t(y) * size_t(a.width) + size_t(x)) * size_t(a.channels) + size_t(c)]) -
                             b.pixels[(size_t(y) * size_t(b.width) + size_t(x)) * size_t(b.channels) + size_t(c)];
            off_sq += d * d;
          }
        }
    }
    // Per pixel, whether it is a firefly of im (header).
    auto firefly_map = [&](const lr::LoadedImage& im, double mean) {
      std::vector<bool> map(size_t(im.width) * size_t(im.height));
      double window[25];
      for (int y = 0; y < im.height; ++y)
        for (int x = 0; x < im.width; ++x) {
          int n = 0;
          for (int dy = -2; dy <= 2; ++dy)
            for (int dx = -2; dx <= 2; ++dx) {
              const int xx = x + dx, yy = y + dy;
              if (xx >= 0 && xx < im.width && yy >= 0 && yy < im.height) window[n++] = pixel(im, xx, yy);
            }
          std::nth_element(window, window + n / 2, window + n);
          const double v = pixel(im, x, y);
          map[size_t(y) * size_t(im.width) + size_t(x)] = v > 3 * window[n / 2] && v > kVisible * mean;
        }
      return map;
    };
    const std::vector<bool> fireflies_a = firefly_map(a, mean_a), fireflies_b = firefly_map(b, mean_b);
    int fireflies_image = 0, fireflies_reference = 0, fireflies_excess = 0, fireflies_excess_bright = 0, fireflies_noise = 0;
    for (int y = 0; y < a.height; ++y)
      for (int x = 0; x < a.width; ++x) {
        const size_t i = size_t(y) * size_t(a.width) + size_t(x);
        fireflies_image += fireflies_a[i];
        fireflies_reference += fireflies_b[i];
        const bool excess = fireflies_a[i] && !fireflies_b[i];
        fireflies_excess += excess;
        fireflies_excess_bright += excess && pixel(a, x, y) > mean_a;
        fireflies_noise += excess && pixel(a, x, y) > 2 * pixel(b, x, y);
      }
    std::printf(
        "{\"rmse\": %.9g, \"rmse_r\": %.9g, \"rmse_g\": %.9g, \"rmse_b\": %.9g, \"mean_image\": %.9g, \"mean_reference\": %.9g, \"z_mean\": %.4f, \"blocks\": %d, "
        "\"max_abs_z_block\": %.4f, \"blocks_over_4\": %d, \"black_mismatch_blocks\": %d, \"black_in_image_blocks\": %d, \"faint_mismatch_blocks\": %d, "
        "\"fireflies_image\": %d, \"fireflies_reference\": %d, \"fireflies_excess\": %d, \"fireflies_excess_bright\": %d, \"fireflies_noise\": %d, \"mean_image_rgb\": [%.9g, %.9g, %.9g], "
        "\"mean_reference_rgb\": [%.9g, %.9g, %.9g], \"pixels_off_mask\": %.0f, \"rmse_off_mask\": %.9g, "
        "\"mean_reference_off_mask\": %.9g}\n",
        std::sqrt(sum_sq / (3 * pixels)), std::sqrt(sum_sq_channel[0] / pixels), std::sqrt(sum_sq_channel[1] / pixels),
        std::sqrt(sum_sq_channel[2] / pixels), mean_a, mean_b, all.z(), bx_count * by_count, max_abs_z,
        over_4, black_mismatch, black_in_image, faint_mismatch, fireflies_image, fireflies_reference, fireflies_excess, fireflies_excess_bright,
        fireflies_noise, channel_a[0] / pixels, channel_a[1] / pixels, channel_a[2] / pixels, channel_b[0] / pixels, channel_b[1] / pixels,
        channel_b[2] / pixels, off_count, off_count > 0 ? std::sqrt(off_sq / (3 * off_count)) : 0.0,
        off_count > 0 ? off_ref / off_count : 0.0);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "exr_compare: %s\n", e.what());
    return 2;
  }
  return 0;
}
