// Image files through OpenImageIO. Images are encoded in memory and written through
// OutputFile (output_file.h): a temporary renamed over a regular file, never a replaced
// device, FIFO or link, no half-written file left behind.
#pragma once
#include <string>
#include <utility>
#include <vector>

#include "core/image.h"
#include "io/output_file.h"  // temporary_path_for, remove_registered_temporaries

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

float srgb_to_linear(float v);
float linear_to_srgb(float v);

}  // namespace lr
