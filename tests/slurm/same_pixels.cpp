// `same_pixels A B`: exit 0 when the two images have the same size and bit-identical pixels
// (as stored: float for EXR, 8-bit for PNG), 1 otherwise (saying where they differ).
#include <OpenImageIO/imageio.h>

#include <cstdio>
#include <vector>

namespace {

bool read(const char* path, OIIO::ImageSpec& spec, std::vector<unsigned char>& bytes) {
  auto in = OIIO::ImageInput::open(path);
  if (!in) {
    std::fprintf(stderr, "same_pixels: %s: %s\n", path, OIIO::geterror().c_str());
    return false;
  }
  spec = in->spec();
  bytes.resize(spec.image_bytes());
  return in->read_image(0, 0, 0, spec.nchannels, spec.format, bytes.data());
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: same_pixels A B\n");
    return 2;
  }
  OIIO::ImageSpec a, b;
  std::vector<unsigned char> pa, pb;
  if (!read(argv[1], a, pa) || !read(argv[2], b, pb)) return 1;
  if (a.width != b.width || a.height != b.height || a.nchannels != b.nchannels || a.format != b.format) {
    std::fprintf(stderr, "same_pixels: %s and %s differ in size or format\n", argv[1], argv[2]);
    return 1;
  }
  for (size_t i = 0; i < pa.size(); ++i)
    if (pa[i] != pb[i]) {
      const size_t pixel = i / a.pixel_bytes();
      std::fprintf(stderr, "same_pixels: %s and %s differ at pixel (%zu, %zu)\n", argv[1], argv[2],
                   pixel % size_t(a.width), pixel / size_t(a.width));
      return 1;
    }
  return 0;
}
