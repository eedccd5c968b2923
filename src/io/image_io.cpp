#include "io/image_io.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <mutex>
#include <string_view>

#include "core/error.h"

namespace lr {
namespace {

namespace fs = std::filesystem;

std::mutex g_temporaries_mutex;
std::vector<std::string> g_temporaries;  // registered, not yet renamed or removed

void unregister_temporary(const std::string& tmp) {
  std::lock_guard lock(g_temporaries_mutex);
  std::erase(g_temporaries, tmp);
}

void remove_temporary(const std::string& tmp) {
  std::error_code ec;
  fs::remove(tmp, ec);
  unregister_temporary(tmp);
}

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

// Writes `pixels` (spec.format, interleaved) to a temporary next to `path`, then renames it.
// On any failure the temporary is gone and InputError names the path.
void write_atomically(const std::string& path, const OIIO::ImageSpec& spec, const void* pixels) {
  auto out = OIIO::ImageOutput::create(path);
  if (!out) {
    (void)OIIO::geterror();
    throw InputError(FileLoc{path}, "no image format writes the extension '" + fs::path(path).extension().string() + "'");
  }
  const std::string tmp = temporary_path_for(path);
  bool ok = out->open(tmp, spec);
  if (ok) ok = out->write_image(spec.format, pixels);
  if (ok) ok = out->close();
  if (!ok) {
    const std::string why = out->geterror();
    out.reset();
    remove_temporary(tmp);
    throw InputError(FileLoc{path}, "cannot write image: " + (why.empty() ? std::string("unknown error") : why));
  }
  out.reset();
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    remove_temporary(tmp);
    throw InputError(FileLoc{path}, "cannot write image: " + ec.message());
  }
  unregister_temporary(tmp);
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

LoadedImage read_from_input(const std::string& name, std::unique_ptr<OIIO::ImageInput> in) {
  if (!in) {
    const std::string why = OIIO::geterror();
    throw InputError(FileLoc{name}, "cannot read image" + (why.empty() ? std::string() : ": " + why));
  }
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0)
    throw InputError(FileLoc{name}, "image has no pixels");
  LoadedImage img;
  img.width = spec.width;
  img.height = spec.height;
  img.channels = spec.nchannels;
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
  if (!in->read_image(0, 0, 0, img.channels, type, data)) {
    const std::string why = in->geterror();
    throw InputError(FileLoc{name}, "cannot decode image: " + why);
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

std::string temporary_path_for(const std::string& final_path) {
  static std::atomic<unsigned> counter{0};
  const fs::path p(final_path);
  // Same folder (so rename is atomic), hidden, keeps the extension (so OIIO and anyone
  // looking at the folder can tell what it is).
  const std::string name = "." + p.stem().string() + ".lrtmp-" + std::to_string(::getpid()) + "-" +
                           std::to_string(counter.fetch_add(1)) + p.extension().string();
  const std::string tmp = (p.parent_path() / name).string();
  std::lock_guard lock(g_temporaries_mutex);
  g_temporaries.push_back(tmp);
  return tmp;
}

void remove_registered_temporaries() {
  std::lock_guard lock(g_temporaries_mutex);
  for (const std::string& tmp : g_temporaries) {
    std::error_code ec;
    fs::remove(tmp, ec);
  }
  g_temporaries.clear();
}

void exit_removing_temporaries(int status) {
  // The lock is never released: no temporary is registered (or created) after this. One
  // registered just before may not exist yet (its writer registers, then creates it), so
  // the list is removed twice, 50 ms apart.
  g_temporaries_mutex.lock();
  for (int round = 0; round < 2; ++round) {
    for (const std::string& tmp : g_temporaries) ::unlink(tmp.c_str());
    if (round == 0) ::usleep(50000);
  }
  ::_exit(status);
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
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw InputError(FileLoc{path}, "image file not found");
  return read_from_input(path, OIIO::ImageInput::open(path));
}

void check_image_header(const std::string& name, const unsigned char* data, size_t size) {
  if (size == 0) throw InputError(FileLoc{name}, "image data is empty");
  OIIO::Filesystem::IOMemReader reader(data, size);
  auto in = OIIO::ImageInput::open(name_for_magic(data, size), nullptr, &reader);
  if (!in) {
    const std::string why = OIIO::geterror();
    throw InputError(FileLoc{name}, "cannot read image" + (why.empty() ? std::string() : ": " + why));
  }
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0) throw InputError(FileLoc{name}, "image has no pixels");
  in->close();
}

LoadedImage read_image_from_memory(const std::string& name, const unsigned char* data, size_t size) {
  if (size == 0) throw InputError(FileLoc{name}, "image data is empty");
  OIIO::Filesystem::IOMemReader reader(data, size);
  return read_from_input(name, OIIO::ImageInput::open(name_for_magic(data, size), nullptr, &reader));
}

}  // namespace lr
