// Loaders against hostile files (issue 14): every count and size checked against the bytes
// that back it before anything is allocated, only regular files read, numbers that would
// overflow the renderer's floats refused, OBJ errors with their line.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <chrono>
#include <functional>
#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "scene/gltf_builder.h"
#include "scene/load_gltf.h"
#include "scene/load_obj.h"
#include "scene/temp_dir.h"
#include "support/input_error.h"

namespace lr {
namespace {

using test::TempDir;

using test::contains;
using test::error_of;

// One triangle's worth of glTF around the given accessor (the POSITION of a mesh), buffer
// and images; 12 bytes of buffer in a data URI.
std::string gltf_with(const std::string& accessor, const std::string& buffers = "",
                      const std::string& extra = "") {
  return R"({"asset":{"version":"2.0"},"buffers":[)" +
         (buffers.empty() ? R"({"byteLength":12,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAA"})"
                          : buffers) +
         R"(],"bufferViews":[{"buffer":0,"byteLength":12}],"accessors":[)" + accessor +
         R"(],"meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],"nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}],"scene":0)" +
         extra + "}";
}

double seconds_for(const std::function<void()>& f) {
  const auto start = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

TEST(LoaderHardening, HugeAccessorCountsFailBeforeAllocating) {
  for (const char* count : {"2147483648", "67108864"}) {
    SCOPED_TRACE(count);
    const std::string doc = gltf_with(std::string(R"({"bufferView":0,"componentType":5126,"type":"VEC3","count":)") + count + "}");
    EXPECT_LT(doc.size(), 400u) << "a few hundred bytes declaring gigabytes";
    std::string message;
    // It took 3.5 GB and 14 s (2^26), or died with bad_alloc (2^31).
    const double s = seconds_for([&] { message = error_of([&] { load_gltf_from_memory(doc, "big.gltf"); }); });
    EXPECT_TRUE(contains(message, "big.gltf: mesh 0 primitive 0 POSITION (accessor 0): ")) << message;
    EXPECT_TRUE(contains(message, "do not fit in bufferView 0 (12 bytes)")) << message;
    EXPECT_LT(s, 1.0);
  }
  // Without a bufferView an accessor is zeros, backed by nothing: bounded too.
  const std::string unbacked = gltf_with(R"({"componentType":5126,"type":"VEC3","count":2147483648})");
  EXPECT_TRUE(contains(error_of([&] { load_gltf_from_memory(unbacked, "zeros.gltf"); }), "without a bufferView is too large"));
}

TEST(LoaderHardening, UrisNamingADirectoryOrAPipeAreRefused) {
  TempDir dir("uris");
  std::filesystem::create_directory(dir.file("folder"));
  std::ofstream(dir.file("dir_buffer.gltf")) << gltf_with(R"({"bufferView":0,"componentType":5126,"type":"VEC3","count":1})",
                                                          R"({"byteLength":12,"uri":"folder"})");
  const std::string buffer = error_of([&] { load_gltf(dir.file("dir_buffer.gltf")); });
  EXPECT_TRUE(contains(buffer, "not a regular file")) << buffer;  // was std::bad_alloc, exit 1

  // An image that is a directory or a named pipe (which blocked forever): a missing texture.
  ASSERT_EQ(::mkfifo(dir.file("pipe.png").c_str(), 0666), 0);
  for (const char* uri : {"folder", "pipe.png"}) {
    SCOPED_TRACE(uri);
    const std::string textured = gltf_with(
        R"({"bufferView":0,"componentType":5126,"type":"VEC3","count":1})", "",
        std::string(R"(,"materials":[{"pbrMetallicRoughness":{"baseColorTexture":{"index":0}}}],"textures":[{"source":0}],"images":[{"uri":")") +
            uri + R"("}])");
    std::ofstream(dir.file("image.gltf")) << textured;
    const std::string message = error_of([&] { load_gltf(dir.file("image.gltf")); });
    EXPECT_TRUE(contains(message, "texture file not found")) << message;
  }
}

// A PNG declaring `width` x `height` RGBA pixels whose data is a few bytes (an IDAT chunk
// that never holds them): the header alone decides what a reader allocates.
std::vector<unsigned char> png_header(uint32_t width, uint32_t height) {
  std::vector<unsigned char> d = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  auto put32 = [&](uint32_t v) {
    for (int s = 24; s >= 0; s -= 8) d.push_back(static_cast<unsigned char>(v >> s));
  };
  auto chunk = [&](const char* type, const std::vector<unsigned char>& body) {
    put32(uint32_t(body.size()));
    const size_t from = d.size();
    d.insert(d.end(), type, type + 4);
    d.insert(d.end(), body.begin(), body.end());
    uint32_t c = 0xffffffffu;  // CRC-32 of type and body (PNG spec, ISO 3309)
    for (size_t i = from; i < d.size(); ++i) {
      c ^= d[i];
      for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
    }
    put32(~c);
  };
  std::vector<unsigned char> ihdr;
  for (const uint32_t v : {width, height})
    for (int s = 24; s >= 0; s -= 8) ihdr.push_back(static_cast<unsigned char>(v >> s));
  for (const unsigned char b : {8, 6, 0, 0, 0}) ihdr.push_back(b);
  chunk("IHDR", ihdr);
  chunk("IDAT", {0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01});  // an empty zlib stream
  chunk("IEND", {});
  return d;
}

TEST(LoaderHardening, HugeDeclaredTextureIsRefusedBeforeAllocating) {
  // 100000 x 100000 RGBA as floats: 160 GB asked for by a 33-byte header.
  const std::string image = R"(,"materials":[{"pbrMetallicRoughness":{"baseColorTexture":{"index":0}}}],)"
                            R"("textures":[{"source":0}],"images":[{"uri":"data:image/png;base64,)" +
                            test::base64(png_header(100000, 100000)) + R"("}])";
  const std::string doc = gltf_with(R"({"bufferView":0,"componentType":5126,"type":"VEC3","count":1})", "", image);
  std::string message;
  const double s = seconds_for([&] { message = error_of([&] { load_gltf_from_memory(doc, "tex.gltf"); }); });
  EXPECT_TRUE(contains(message, "image is 100000 x 100000 px")) << message;
  EXPECT_LT(s, 2.0);
}

TEST(LoaderHardening, ColourFactorsBeyondFloatAreErrors) {
  const std::string doc = gltf_with(R"({"bufferView":0,"componentType":5126,"type":"VEC3","count":1})", "",
                                    R"(,"materials":[{"emissiveFactor":[1e39,0,0]}])");
  const std::string message = error_of([&] { load_gltf_from_memory(doc, "hot.gltf"); });
  EXPECT_TRUE(contains(message, "hot.gltf: material 0: a colour factor (1e+39) is out of range")) << message;  // was +inf radiance
}

TEST(LoaderHardening, ObjErrorsNameTheLine) {
  EXPECT_EQ(error_of([] { load_obj_from_memory("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", "", "n.obj"); }),
            "n.obj:2:3: coordinate 'nan' is not finite (or beyond 1e30)");  // tinyobjloader read it as 0
  EXPECT_EQ(error_of([] { load_obj_from_memory("v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 9\n", "", "i.obj"); }),
            "i.obj:5:7: vertex index 9 is out of range (3 vertices)");
  EXPECT_EQ(error_of([] { load_obj_from_memory("v 0 0 0\nf 1 -2 1\n", "", "r.obj"); }),
            "r.obj:2:5: vertex index -2 is out of range (1 so far)");
  EXPECT_EQ(error_of([] { load_obj_from_memory("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/7 3/1\n", "", "t.obj"); }),
            "t.obj:5:7: texture coordinate index 7 is out of range (1 texture coordinates)");
  EXPECT_EQ(error_of([] { load_obj_from_memory("v 0 0 0\nv 1 x 0\n", "", "x.obj"); }), "x.obj:2:5: coordinate 'x' is not a number");
}

TEST(LoaderHardening, ObjNormalIndexOutOfRangeFallsBackToTheGeometricNormal) {
  const Scene s = load_obj_from_memory("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//5 3//1\n", "", "vn.obj");
  ASSERT_EQ(s.meshes.size(), 1u);
  EXPECT_EQ(s.meshes[0].indices.size(), 3u);
  bool warned = false;
  for (const std::string& w : s.warnings) warned = warned || contains(w, "vn.obj:5:8: normal index 5 is out of range");
  EXPECT_TRUE(warned);
  // The corner without a normal has the zero normal, for which the accelerator uses the
  // geometric one (load_obj.cpp); the other two keep the file's.
  ASSERT_EQ(s.meshes[0].normals.size(), 3u);
  int zero = 0;
  for (const Vec3f& n : s.meshes[0].normals) zero += n == Vec3f{};
  EXPECT_EQ(zero, 1);
}

}  // namespace
}  // namespace lr
