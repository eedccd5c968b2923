// A float RGB image in memory, row-major, top row first.
#pragma once
#include <cstddef>
#include <vector>

#include "core/vec.h"

namespace lr {

struct ImageRgb {
  int width = 0, height = 0;
  std::vector<Rgb> pixels;  // width * height
  ImageRgb() = default;
  ImageRgb(int w, int h) : width(w), height(h), pixels(size_t(w) * size_t(h)) {}
  Rgb& at(int x, int y) { return pixels[size_t(y) * size_t(width) + size_t(x)]; }
  const Rgb& at(int x, int y) const { return pixels[size_t(y) * size_t(width) + size_t(x)]; }
};

}  // namespace lr
