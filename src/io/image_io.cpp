#include "io/image_io.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string_view>

#include "core/error.h"

namespace lr {
namespace {

namespace fs = std::filesystem;

std::string lower_extension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return ext;
}

void apply_metadata(OIIO::ImageSpec& spec, const ImageMetadata& md) {
  for (const auto& [name, value] : md.strings) spec.attribute(name, value);
  for (const auto& [name, value] : md.floats) spec.attribute(name, value);
  for (const auto& [name, value] : md.ints) spec.attribute(name, value);
}

// Encodes `pixels` (spec.format, interleaved) in memory in the format of `path`'s extension
// and writes the bytes through OutputFile (temporary + rename, or written through a device,
// FIFO or link: output_file.h). On any failure nothing is left and InputError names the path.
void write_atomically(const std::string& path, const OIIO::ImageSpec& spec, const void* pixels) {
  auto out = OIIO::ImageOutput::create(path);
  if (!out) {
    (void)OIIO::geterror();
    throw InputError(FileLoc{path}, "no image format writes the extension '" + fs::path(path).extension().string() + "'");
  }
  std::vector<unsigned char> encoded;
  bool ok = true;
  if (out->supports("ioproxy")) {
    OIIO::Filesystem::IOVecOutput memory(encoded);
    ok = out->set_ioproxy(&memory) && out->open(path, spec) && out->write_image(spec.format, pixels) && out->close();
  } else {
    // A format without in-memory output goes through a private temporary file.
    const std::string scratch = temporary_path_for((fs::temp_directory_path() / fs::path(path).filename()).string());
    ok = out->open(scratch, spec) && out->write_image(spec.format, pixels) && out->close();
    if (ok) {
      std::ifstream in(scratch, std::ios::binary);
      encoded.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
      ok = !in.bad();
    }
    std::error_code ec;
    fs::remove(scratch, ec);
  }
  if (!ok) {
    const std::string why = out->geterror();
    throw InputError(FileLoc{path}, "cannot encode the image: " + (why.empty() ? std::string("unknown error") : why));
  }
  out.reset();
  write_output_file(path, std::string_view(reinterpret_cast<const char*>(encoded.data()), encoded.size()));
}

// Picks a file name OIIO recognises for in-memory data, from the format's magic bytes.
std::string name_for_magic(const unsigned char* d, size_t n) {
  auto starts = [&](std::string_view magic) {
    return n >= magic.size() && std::equal(magic.begin(), magic.end(), d, [](char a, unsigned char b) {
             return static_cast<unsigned char>(a) == b;
           });
  };
  if (starts("\x89PNG")) return "memory.png";
  if (starts("\xFF\xD8\xFF")) return "memory.jpg";
  if (starts("\x76\x2F\x31\x01")) return "memory.exr";
  if (starts("#?")) return "memory.hdr";
  if (starts("BM")) return "memory.bmp";
  if (starts("II*") || starts("MM\x00*")) return "memory.tif";
  if (n >= 12 && starts("RIFF") && std::string_view(reinterpret_cast<const char*>(d) + 8, 4) == "WEBP")
    return "memory.webp";
  if (starts("GIF8")) return "memory.gif";
  return "memory.tga";  // TGA has no magic number; a wrong guess fails with a clear message
}

constexpr uint64_t kMaxImagePixels = uint64_t(1) << 28;
constexpr uint64_t kMaxImageValues = uint64_t(1) << 30;  // 4 GiB as floats

// Pixels are allocated from the header's size before a byte is decoded: a header declaring
// 10^6 x 10^6 px would ask for terabytes.
void check_image_size(const std::string& name, const OIIO::ImageSpec& spec) {
  if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0) throw InputError(FileLoc{name}, "image has no pixels");
  const uint64_t pixels = uint64_t(spec.width) * uint64_t(spec.height);
  if (pixels > kMaxImagePixels || pixels * uint64_t(spec.nchannels) > kMaxImageValues)
    throw InputError(FileLoc{name}, "image is " + std::to_string(spec.width) + " x " + std::to_string(spec.height) +
                                        " px with " + std::to_string(spec.nchannels) +
                                        " channels; lensrender reads images of up to " +
                                        std::to_string(kMaxImagePixels) + " px (16384 x 16384) and " +
                                        std::to_string(kMaxImageValues) + " values");
}

LoadedImage read_from_input(const std::string& name, std::unique_ptr<OIIO::ImageInput> in) {
  if (!in) {
    const std::string why = OIIO::geterror();
    throw InputError(FileLoc{name}, "cannot read image" + (why.empty() ? std::string() : ": " + why));
  }
  const OIIO::ImageSpec& spec = in->spec();
  check_image_size(name, spec);
  LoadedImage img;
  img.width = spec.width;
  img.height = spec.height;
  img.channels = spec.nchannels;
  img.channel_names = spec.channelnames;
  const auto base = spec.format.basetype;
  const bool eight = base == OIIO::TypeDesc::UINT8 || base == OIIO::TypeDesc::INT8;
  const bool sixteen = base == OIIO::TypeDesc::UINT16 || base == OIIO::TypeDesc::INT16;
  img.is_8bit_or_16bit = eight || sixteen;
  // Kept in the file's precision: a 2048^2 RGB JPEG is 12 MB, not 48 MB of floats.
  const size_t n = size_t(img.width) * size_t(img.height) * size_t(img.channels);
  void* data = nullptr;
  OIIO::TypeDesc type = OIIO::TypeDesc::FLOAT;
  if (eight) {
    img.pixels8.resize(n);
    data = img.pixels8.data();
    type = OIIO::TypeDesc::UINT8;
  } else if (sixteen) {
    img.pixels16.resize(n);
    data = img.pixels16.data();
    type = OIIO::TypeDesc::UINT16;
  } else {
    img.pixels.resize(n);
    data = img.pixels.data();
  }
  // A file that ends early or holds corrupt data: libjpeg fills what is missing with grey and
  // only warns, which OpenImageIO records as the reader's error while read_image succeeds.
  const bool read = in->read_image(0, 0, 0, img.channels, type, data);
  if (!read || in->has_error()) {
    std::string why = in->geterror();
    while (!why.empty() && (why.back() == '\n' || why.back() == ' ')) why.pop_back();
    throw InputError(FileLoc{name}, "cannot decode image (truncated or corrupt)" + (why.empty() ? "" : ": " + why));
  }
  in->close();
  return img;
}

}  // namespace

float unorm8_value(uint8_t v) {
  float f = 0;
  OIIO::convert_pixel_values(OIIO::TypeDesc::UINT8, &v, OIIO::TypeDesc::FLOAT, &f, 1);
  return f;
}

float unorm16_value(uint16_t v) {
  float f = 0;
  OIIO::convert_pixel_values(OIIO::TypeDesc::UINT16, &v, OIIO::TypeDesc::FLOAT, &f, 1);
  return f;
}

float srgb_to_linear(float v) {
  // IEC 61966-2-1.
  return v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f);
}

float linear_to_srgb(float v) {
  return v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}

void write_image_linear(const std::string& path, const ImageRgb& image, const ImageMetadata& metadata) {
  LR_CHECK(image.width > 0 && image.height > 0 && image.pixels.size() == size_t(image.width) * size_t(image.height));
  OIIO::ImageSpec spec(image.width, image.height, 3, OIIO::TypeDesc::FLOAT);
  const std::string ext = lower_extension(path);
  if (ext == ".exr") spec.attribute("compression", "zip");
  spec.attribute("oiio:ColorSpace", "Linear");
  apply_metadata(spec, metadata);
  write_atomically(path, spec, image.pixels.data());
}

void write_exr_with_channels(const std::string& path, const ImageRgb& image, const std::vector<std::string>& extra_channels,
                             const std::vector<float>& extra_pixels, const ImageMetadata& metadata) {
  const size_t n = image.pixels.size(), extra = extra_channels.size(), channels = 3 + extra;
  LR_CHECK(image.width > 0 && image.height > 0 && n == size_t(image.width) * size_t(image.height) &&
           extra_pixels.size() == n * extra);
  OIIO::ImageSpec spec(image.width, image.height, int(channels), OIIO::TypeDesc::FLOAT);
  spec.channelnames = {"R", "G", "B"};
  spec.channelnames.insert(spec.channelnames.end(), extra_channels.begin(), extra_channels.end());
  spec.attribute("compression", "zip");
  spec.attribute("oiio:ColorSpace", "Linear");
  apply_metadata(spec, metadata);
  std::vector<float> pixels(n * channels);
  for (size_t i = 0; i < n; ++i) {
    for (int c = 0; c < 3; ++c) pixels[i * channels + size_t(c)] = image.pixels[i][c];
    std::copy_n(extra_pixels.data() + i * extra, extra, pixels.data() + i * channels + 3);
  }
  write_atomically(path, spec, pixels.data());
}

void write_image_srgb(const std::string& path, const ImageRgb& image, float exposure_scale,
                      const ImageMetadata& metadata) {
  LR_CHECK(image.width > 0 && image.height > 0 && image.pixels.size() == size_t(image.width) * size_t(image.height));
  std::vector<unsigned char> bytes(image.pixels.size() * 3);
  for (size_t i = 0; i < image.pixels.size(); ++i) {
    for (int c = 0; c < 3; ++c) {
      float v = image.pixels[i][c] * exposure_scale;
      v = std::isfinite(v) ? std::clamp(v, 0.0f, 1.0f) : 0.0f;
      bytes[3 * i + size_t(c)] = static_cast<unsigned char>(std::lround(linear_to_srgb(v) * 255.0f));
    }
  }
  OIIO::ImageSpec spec(image.width, image.height, 3, OIIO::TypeDesc::UINT8);
  spec.attribute("oiio:ColorSpace", "sRGB");
  apply_metadata(spec, metadata);
  write_atomically(path, spec, bytes.data());
}

void write_image(const std::string& path, const ImageRgb& image, float exposure_scale, const ImageMetadata& metadata) {
  const std::string ext = lower_extension(path);
  if (ext == ".exr" || ext == ".hdr" || ext == ".tif" || ext == ".tiff" || ext == ".pfm")
    write_image_linear(path, image, metadata);
  else
    write_image_srgb(path, image, exposure_scale, metadata);
}

LoadedImage read_image(const std::string& path) {
  // Only regular files: a FIFO would block the read forever, a device never end; a folder or
  // a symlink loop is not a missing file either (issue 25).
  if (const std::string problem = input_file_problem(path); !problem.empty())
    throw InputError(FileLoc{path}, problem == "no such file" ? "image file not found" : problem);
  return read_from_input(path, OIIO::ImageInput::open(path));
}

std::string input_file_problem(const std::string& path) {
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (status.type() == fs::file_type::not_found) return "no such file";
  if (!fs::is_regular_file(status)) return "not a regular file";
  return "";
}

void check_image_header(const std::string& name, const unsigned char* data, size_t size) {
  if (size == 0) throw InputError(FileLoc{name}, "image data is empty");
  OIIO::Filesystem::IOMemReader reader(data, size);
  auto in = OIIO::ImageInput::open(name_for_magic(data, size), nullptr, &reader);
  if (!in) {
    const std::string why = OIIO::geterror();
    throw InputError(FileLoc{name}, "cannot read image" + (why.empty() ? std::string() : ": " + why));
  }
  check_image_size(name, in->spec());
  in->close();
}

LoadedImage read_image_from_memory(const std::string& name, const unsigned char* data, size_t size) {
  if (size == 0) throw InputError(FileLoc{name}, "image data is empty");
  OIIO::Filesystem::IOMemReader reader(data, size);
  return read_from_input(name, OIIO::ImageInput::open(name_for_magic(data, size), nullptr, &reader));
}

}  // namespace lr
