// Test helper of the Python module's tests: `python_test_exr_dump IMAGE.exr OUT` reads an
// image through OpenImageIO (io/image_io.h, not the module) and writes to OUT one text line
// "WIDTH HEIGHT CHANNELS NAME..." followed by its float32 pixels, interleaved, top row first.
#include <cstdio>
#include <exception>

#include "io/image_io.h"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: python_test_exr_dump IMAGE.exr OUT\n");
    return 2;
  }
  try {
    const lr::LoadedImage image = lr::read_image(argv[1]);
    std::FILE* out = std::fopen(argv[2], "wb");
    if (!out) return 1;
    std::fprintf(out, "%d %d %d", image.width, image.height, image.channels);
    for (const auto& name : image.channel_names) std::fprintf(out, " %s", name.c_str());
    std::fprintf(out, "\n");
    std::fwrite(image.pixels.data(), sizeof(float), image.pixels.size(), out);
    return std::fclose(out) == 0 ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "python_test_exr_dump: %s\n", e.what());
    return 1;
  }
}
