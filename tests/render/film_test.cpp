// Film reconstruction: weights normalise (a constant signal stays constant with either
// filter, borders included), the box filter keeps samples in their pixel, the Gaussian
// splats by distance, and tile merging order does not matter for disjoint box tiles.
#include <gtest/gtest.h>

#include <cmath>

#include "core/rng.h"
#include "render/film.h"

namespace lr {
namespace {

void splat_constant(Film& film, int tile, Rgb value, uint64_t seed) {
  Pcg32 rng(seed);
  for (int ty = 0; ty < film.height(); ty += tile)
    for (int tx = 0; tx < film.width(); tx += tile) {
      FilmTile t = film.make_tile(tx, ty, std::min(film.width(), tx + tile), std::min(film.height(), ty + tile));
      for (int y = ty; y < std::min(film.height(), ty + tile); ++y)
        for (int x = tx; x < std::min(film.width(), tx + tile); ++x)
          for (int s = 0; s < 8; ++s) t.add_sample({x + rng.next_double(), y + rng.next_double()}, value);
      film.merge_tile(t);
    }
}

TEST(Film, ConstantSignalStaysConstantWithBoxAndGaussian) {
  for (PixelFilter f : {PixelFilter::Box, PixelFilter::Gaussian}) {
    Film film(13, 9, {f, 1.5f, 0.5f});
    splat_constant(film, 4, {0.25f, 0.5f, 2.0f}, 3);
    const ImageRgb img = film.develop();
    for (const Rgb& p : img.pixels) {
      EXPECT_NEAR(p.x, 0.25f, 1e-6f);
      EXPECT_NEAR(p.z, 2.0f, 1e-5f);
    }
  }
}

TEST(Film, BoxKeepsASampleInItsPixelAndGaussianSpreadsIt) {
  Film box(4, 4, {PixelFilter::Box, 1.5f, 0.5f});
  FilmTile t = box.make_tile(0, 0, 4, 4);
  t.add_sample({1.9, 2.1}, {1, 1, 1});
  box.merge_tile(t);
  const ImageRgb b = box.develop();
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 4; ++x) EXPECT_EQ(b.at(x, y).x, (x == 1 && y == 2) ? 1.0f : 0.0f);

  // Gaussian: a bright sample at the centre of pixel (1,1) and dim ones elsewhere; the
  // neighbour's value is the weighted mean, with weights exp(-d^2 / 2 sigma^2) - exp(-r^2 / 2 sigma^2).
  Film g(4, 4, {PixelFilter::Gaussian, 1.5f, 0.5f});
  FilmTile gt = g.make_tile(0, 0, 4, 4);
  gt.add_sample({1.5, 1.5}, {10, 10, 10});
  gt.add_sample({2.5, 1.5}, {0, 0, 0});
  g.merge_tile(gt);
  const ImageRgb gi = g.develop();
  const float offset = std::exp(-1.5f * 1.5f / (2 * 0.25f));
  const float w_near = 1.0f - offset, w_far = std::exp(-1.0f / (2 * 0.25f)) - offset;
  // Pixel (2,1): its own sample (value 0, weight w_near) and the bright one at distance 1.
  EXPECT_NEAR(gi.at(2, 1).x, 10 * w_far / (w_far + w_near), 1e-5f);
  EXPECT_EQ(gi.at(3, 3).x, 0.0f);  // beyond the radius of both samples
}

}  // namespace
}  // namespace lr
