// Image files: EXR round trip with metadata, sRGB encoding against published values, atomic
// writes (no temporary left, nothing left after a failure), decoding from memory.
#include "io/image_io.h"

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "core/error.h"

namespace lr {
namespace {

namespace fs = std::filesystem;

// A fresh, empty folder per test, removed afterwards.
class TempDir {
 public:
  explicit TempDir(const std::string& name)
      : m_path(fs::temp_directory_path() / ("lr_io_test_" + std::to_string(::getpid()) + "_" + name)) {
    fs::remove_all(m_path);
    fs::create_directories(m_path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::permissions(m_path, fs::perms::owner_all, fs::perm_options::add, ec);
    fs::remove_all(m_path, ec);
  }
  std::string file(const std::string& name) const { return (m_path / name).string(); }
  std::vector<std::string> entries() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(m_path)) names.push_back(e.path().filename().string());
    return names;
  }
  const fs::path& path() const { return m_path; }

 private:
  fs::path m_path;
};

ImageRgb gradient(int w, int h) {
  ImageRgb img(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) img.at(x, y) = {0.1f * float(x), 3.5f * float(y), float(x * y) + 0.25f};
  return img;
}

TEST(ImageIo, ExrRoundTripKeepsFloatsAndMetadata) {
  TempDir dir("exr");
  const ImageRgb img = gradient(5, 3);
  ImageMetadata md;
  md.strings = {{"lensrender:lens", "dgauss.dat"}};
  md.floats = {{"lensrender:efl_mm", 50.358f}};
  md.ints = {{"lensrender:spp", 64}};
  const std::string path = dir.file("out.exr");
  write_image_linear(path, img, md);
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"out.exr"}) << "no temporary may be left";

  const LoadedImage back = read_image(path);
  ASSERT_EQ(back.width, 5);
  ASSERT_EQ(back.height, 3);
  ASSERT_EQ(back.channels, 3);
  EXPECT_FALSE(back.is_8bit_or_16bit);
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 5; ++x)
      for (int c = 0; c < 3; ++c) EXPECT_EQ(back.pixels[size_t((y * 5 + x) * 3 + c)], img.at(x, y)[c]);

  auto in = OIIO::ImageInput::open(path);
  ASSERT_TRUE(in);
  const OIIO::ImageSpec& spec = in->spec();
  EXPECT_EQ(spec.get_string_attribute("lensrender:lens"), "dgauss.dat");
  EXPECT_FLOAT_EQ(spec.get_float_attribute("lensrender:efl_mm"), 50.358f);
  EXPECT_EQ(spec.get_int_attribute("lensrender:spp"), 64);
  EXPECT_EQ(spec.format, OIIO::TypeDesc::FLOAT);
}

TEST(ImageIo, PngEncodesSrgbAsPublished) {
  TempDir dir("png");
  // Published 8-bit sRGB codes of linear values (IEC 61966-2-1): 0.18 -> 118, 0.5 -> 188,
  // 0.001 -> 3 (linear segment 12.92 v), 1 -> 255; above 1 clamps; NaN writes 0.
  ImageRgb img(4, 2);
  img.at(0, 0) = {0, 0.18f, 0.5f};
  img.at(1, 0) = {0.001f, 1.0f, 2.0f};
  img.at(2, 0) = {std::nanf(""), -1.0f, 0.5f};
  img.at(3, 0) = {0.25f, 0.09f, 0.5f};  // with exposure 2: 0.5, 0.18, 1
  const std::string path = dir.file("out.png");
  write_image_srgb(path, img, 1.0f);
  LoadedImage back = read_image(path);
  ASSERT_TRUE(back.is_8bit_or_16bit);
  ASSERT_EQ(back.channels, 3);
  ASSERT_EQ(back.pixels8.size(), 4u * 2u * 3u);  // kept as 8-bit codes
  auto code = [&](int x, int y, int c) { return int(back.pixels8[size_t((y * 4 + x) * 3 + c)]); };
  EXPECT_EQ(code(0, 0, 0), 0);
  EXPECT_EQ(code(0, 0, 1), 118);
  EXPECT_EQ(code(0, 0, 2), 188);
  EXPECT_EQ(code(1, 0, 0), 3);
  EXPECT_EQ(code(1, 0, 1), 255);
  EXPECT_EQ(code(1, 0, 2), 255);
  EXPECT_EQ(code(2, 0, 0), 0);
  EXPECT_EQ(code(2, 0, 1), 0);

  const std::string scaled = dir.file("scaled.png");
  write_image_srgb(scaled, img, 2.0f);
  back = read_image(scaled);
  EXPECT_EQ(code(3, 0, 0), 188);
  EXPECT_EQ(code(3, 0, 1), 118);
  EXPECT_EQ(code(3, 0, 2), 255);
}

TEST(ImageIo, SrgbTransferFunctionsInvertEachOther) {
  for (float v = 0; v <= 1.0f; v += 1.0f / 64) EXPECT_NEAR(srgb_to_linear(linear_to_srgb(v)), v, 1e-5f);
  EXPECT_NEAR(srgb_to_linear(188.0f / 255), 0.50289f, 1e-4f);  // ((188/255 + 0.055) / 1.055)^2.4
  EXPECT_NEAR(linear_to_srgb(0.0031308f), 0.04045f, 1e-5f);  // the two segments meet
}

TEST(ImageIo, WriteImageDispatchesOnExtension) {
  TempDir dir("dispatch");
  const ImageRgb img = gradient(3, 2);
  write_image(dir.file("a.exr"), img, 1, {});
  write_image(dir.file("b.tif"), img, 1, {});
  write_image(dir.file("c.png"), img, 1, {});
  write_image(dir.file("d.hdr"), img, 1, {});
  EXPECT_FALSE(read_image(dir.file("a.exr")).is_8bit_or_16bit);
  EXPECT_FALSE(read_image(dir.file("b.tif")).is_8bit_or_16bit);
  EXPECT_TRUE(read_image(dir.file("c.png")).is_8bit_or_16bit);
  EXPECT_NEAR(read_image(dir.file("d.hdr")).pixels[5], img.at(1, 0).z, 0.02f);  // RGBE: 8-bit mantissa
  EXPECT_EQ(dir.entries().size(), 4u);
}

TEST(ImageIo, FailedWriteLeavesNothing) {
  TempDir dir("fail");
  const ImageRgb img = gradient(2, 2);
  const std::string missing_dir = dir.file("no/such/dir/out.exr");
  try {
    write_image_linear(missing_dir, img);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(missing_dir), std::string::npos) << e.what();
  }
  EXPECT_THROW(write_image_srgb(dir.file("out.unknownext"), img, 1), InputError);
  EXPECT_TRUE(dir.entries().empty());

  if (::geteuid() != 0) {  // root writes anywhere
    const fs::path ro = dir.path() / "readonly";
    fs::create_directory(ro);
    fs::permissions(ro, fs::perms::owner_read | fs::perms::owner_exec);
    EXPECT_THROW(write_image_srgb((ro / "out.png").string(), img, 1), InputError);
    fs::permissions(ro, fs::perms::owner_all);
    EXPECT_TRUE(fs::is_empty(ro));
  }
}

// A texture path that is missing, a folder or a symlink loop: each says which.
TEST(ImageIo, ReadingWhatIsNotARegularFileSaysSo) {
  TempDir dir("kinds");
  fs::create_directory(dir.path() / "folder");
  fs::create_symlink(dir.path() / "loop_b", dir.path() / "loop_a");
  fs::create_symlink(dir.path() / "loop_a", dir.path() / "loop_b");
  auto message = [](const std::string& path) {
    try {
      read_image(path);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message(dir.file("missing.png")), dir.file("missing.png") + ": image file not found");
  EXPECT_EQ(message(dir.file("folder")), dir.file("folder") + ": not a regular file");
  EXPECT_EQ(message(dir.file("loop_a")), dir.file("loop_a") + ": not a regular file");
}

TEST(ImageIo, RegisteredTemporariesAreRemoved) {
  TempDir dir("temps");
  const std::string tmp = temporary_path_for(dir.file("final.exr"));
  EXPECT_EQ(fs::path(tmp).parent_path(), dir.path()) << "same folder, so the rename is atomic";
  EXPECT_EQ(fs::path(tmp).extension(), ".exr");
  std::ofstream(tmp) << "partial";
  ASSERT_TRUE(fs::exists(tmp));
  remove_registered_temporaries();
  EXPECT_FALSE(fs::exists(tmp));
}

TEST(ImageIo, DecodesFromMemoryLikeFromFile) {
  TempDir dir("memory");
  const ImageRgb img = gradient(4, 4);
  for (const char* name : {"m.png", "m.exr"}) {
    const std::string path = dir.file(name);
    write_image(path, img, 0.2f, {});
    std::ifstream in(path, std::ios::binary);
    const std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const LoadedImage a = read_image(path);
    const LoadedImage b = read_image_from_memory("<memory>", bytes.data(), bytes.size());
    EXPECT_EQ(a.width, b.width);
    EXPECT_EQ(a.channels, b.channels);
    EXPECT_EQ(a.is_8bit_or_16bit, b.is_8bit_or_16bit);
    EXPECT_EQ(a.pixels, b.pixels) << name;
  }
  const unsigned char junk[] = {1, 2, 3, 4, 5, 6, 7, 8};
  EXPECT_THROW(read_image_from_memory("junk", junk, sizeof junk), InputError);
}

TEST(ImageIo, MissingFileNamesThePath) {
  try {
    read_image("/nonexistent/texture.png");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/texture.png"), std::string::npos);
  }
}

}  // namespace
}  // namespace lr
