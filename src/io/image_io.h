// Image files through OpenImageIO. Every write goes to a temporary name in the same
// folder and is renamed when complete, so no half-written file is ever left behind.
#pragma once
#include <string>
#include <utility>
#include <vector>

#include "core/image.h"

namespace lr {

struct ImageMetadata {
  // (name, value) pairs written as string attributes, e.g. {"lensrender:lens", "dgauss.dat"}.
  std::vector<std::pair<std::string, std::string>> strings;
  std::vector<std::pair<std::string, float>> floats;
  std::vector<std::pair<std::string, int>> ints;
};

// Linear float EXR (or any float format OIIO writes: .hdr, .tif).
void write_image_linear(const std::string& path, const ImageRgb& image, const ImageMetadata& metadata = {});
// 8-bit sRGB (PNG, JPEG, ...) after multiplying by `exposure_scale`; clamps to [0,1].
void write_image_srgb(const std::string& path, const ImageRgb& image, float exposure_scale,
                      const ImageMetadata& metadata = {});
// Writes by extension: .exr/.hdr/.tif(f)/.pfm linear float; anything else 8-bit sRGB.
void write_image(const std::string& path, const ImageRgb& image, float exposure_scale, const ImageMetadata& metadata);

struct LoadedImage {
  int width = 0, height = 0, channels = 0;
  std::vector<float> pixels;  // as stored (8-bit formats scaled to [0,1], no colour decoding)
  bool is_8bit_or_16bit = false;  // integer formats (colour textures in such files are sRGB)
};
// Throws InputError naming the path if it cannot be read.
LoadedImage read_image(const std::string& path);
// Decodes an image from memory (data URIs, .glb buffers); `name` is for messages.
LoadedImage read_image_from_memory(const std::string& name, const unsigned char* data, size_t size);

// Temporary outputs: register before writing, so `main` can remove them on failure.
std::string temporary_path_for(const std::string& final_path);
void remove_registered_temporaries();
// Removes every registered temporary and ends the process at once with `status` (a second
// SIGINT/SIGTERM); callable from any thread, never returns, runs no destructors.
[[noreturn]] void exit_removing_temporaries(int status);

float srgb_to_linear(float v);
float linear_to_srgb(float v);

}  // namespace lr
