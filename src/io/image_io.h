// Image files through OpenImageIO. Images are encoded in memory and written through
// OutputFile (output_file.h): a temporary renamed over a regular file, never a replaced
// device, FIFO or link, no half-written file left behind.
#pragma once
#include <cstdint>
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
// Linear float EXR of R, G, B and `extra_channels` (the AOVs: extra_pixels holds their
// values interleaved, extra_channels.size() per pixel, top row first).
void write_exr_with_channels(const std::string& path, const ImageRgb& image, const std::vector<std::string>& extra_channels,
                             const std::vector<float>& extra_pixels, const ImageMetadata& metadata = {});
// 8-bit sRGB (PNG, JPEG, ...) after multiplying by `exposure_scale`; clamps to [0,1].
void write_image_srgb(const std::string& path, const ImageRgb& image, float exposure_scale,
                      const ImageMetadata& metadata = {});
// Writes by extension: .exr/.hdr/.tif(f)/.pfm linear float; anything else 8-bit sRGB.
void write_image(const std::string& path, const ImageRgb& image, float exposure_scale, const ImageMetadata& metadata);

// An image as its file stores it: 8-bit formats in pixels8, 16-bit ones in pixels16 (no
// colour decoding; unorm8_value / unorm16_value give the [0, 1] floats), anything else as
// float in pixels. Interleaved, top row first.
struct LoadedImage {
  int width = 0, height = 0, channels = 0;
  std::vector<std::string> channel_names;  // as the file names them (EXR: in its order, R G B and the AOVs)
  std::vector<float> pixels;
  std::vector<uint8_t> pixels8;
  std::vector<uint16_t> pixels16;
  bool is_8bit_or_16bit = false;  // integer formats (colour textures in such files are sRGB)
};
// The float OpenImageIO makes of an 8- or 16-bit integer value (v / 255, v / 65535), so
// that integer texels decode to exactly what a float read gives.
float unorm8_value(uint8_t v);
float unorm16_value(uint16_t v);
// Throws InputError naming the path if it cannot be read.
LoadedImage read_image(const std::string& path);
// Why `path` cannot be read as an input file: "no such file", or "not a regular file" for a
// folder, FIFO, device or symbolic-link loop (a FIFO blocks a read forever, a device never
// ends, OpenImageIO names neither); "" for a regular file or a link to one.
std::string input_file_problem(const std::string& path);
// Decodes an image from memory (data URIs, .glb buffers); `name` is for messages.
LoadedImage read_image_from_memory(const std::string& name, const unsigned char* data, size_t size);
// Reads only the header of an image in memory: throws the InputError read_image_from_memory
// would for a file that is not an image, has no pixels or declares more than the size
// limit (2^28 px), without decoding any pixel.
void check_image_header(const std::string& name, const unsigned char* data, size_t size);

float srgb_to_linear(float v);
float linear_to_srgb(float v);

}  // namespace lr
