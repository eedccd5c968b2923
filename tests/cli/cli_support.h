// The harness of the end-to-end tests (cli_test.cpp, hardening_cli_test.cpp): tiny scenes
// written by the test, the built `lensrender` run in a temporary folder, its outputs and
// images read back.
#pragma once
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

// Everything in an unnamed namespace: each test file has its own copy.
namespace lr_cli_test {
namespace {

const std::string kBinary = LR_LENSRENDER_BINARY;
const std::string kSourceDir = LR_SOURCE_DIR;
const std::string kLens = kSourceDir + "/lenses/dgauss.dat";

std::string base64(const std::string& bytes) {
  static const char* table = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = (unsigned char)bytes[i] << 16 | (unsigned char)bytes[i + 1] << 8 | (unsigned char)bytes[i + 2];
    for (int s = 18; s >= 0; s -= 6) out += table[(v >> s) & 63];
  }
  if (i < bytes.size()) {
    unsigned v = (unsigned char)bytes[i] << 16;
    if (i + 1 < bytes.size()) v |= (unsigned char)bytes[i + 1] << 8;
    out += table[(v >> 18) & 63];
    out += table[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? table[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

// A white Lambertian square facing the camera at z = -depth_m (20 m wide), a camera node at
// the origin looking down -Z (glTF convention), no lights (the tests add --env).
std::string plane_gltf(double depth_m) {
  const float z = float(-depth_m);
  const float positions[12] = {-10, -10, z, 10, -10, z, 10, 10, z, -10, 10, z};
  const uint16_t indices[6] = {0, 1, 2, 0, 2, 3};
  std::string bytes(reinterpret_cast<const char*>(positions), sizeof positions);
  bytes.append(reinterpret_cast<const char*>(indices), sizeof indices);
  std::ostringstream s;
  s << R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0,1]}],)"
    << R"("nodes":[{"mesh":0},{"camera":0,"name":"cam"}],)"
    << R"("cameras":[{"type":"perspective","perspective":{"yfov":0.7,"znear":0.01}}],)"
    << R"("materials":[{"pbrMetallicRoughness":{"baseColorFactor":[1,1,1,1],"metallicFactor":0,"roughnessFactor":1}}],)"
    << R"("meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1,"material":0}]}],)"
    << R"("accessors":[{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[-10,-10,)" << z
    << R"(],"max":[10,10,)" << z << R"(]},{"bufferView":1,"componentType":5123,"count":6,"type":"SCALAR"}],)"
    << R"("bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":48},{"buffer":0,"byteOffset":48,"byteLength":12}],)"
    << R"("buffers":[{"byteLength":60,"uri":"data:application/octet-stream;base64,)" << base64(bytes) << R"("}]})";
  return s.str();
}

void write_file(const fs::path& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
}

std::string read_file(const fs::path& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

struct RunResult {
  int exit_code = -1;
  std::string out, err;
};

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    m_dir = fs::temp_directory_path() / ("lensrender_cli_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(m_dir);
    fs::create_directories(m_dir);
    fs::create_directory_symlink(kSourceDir + "/lenses", m_dir / "lenses");
    write_file(m_dir / "scene.gltf", plane_gltf(3.0));
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(m_dir);
  }

  // Runs lensrender with `args` (shell syntax) in the test's folder; `wrapper` goes before
  // the binary (e.g. "timeout 60").
  RunResult run(const std::string& args, const std::string& wrapper = "") {
    const std::string cmd =
        "cd '" + m_dir.string() + "' && " + wrapper + " '" + kBinary + "' " + args + " >stdout.txt 2>stderr.txt";
    const int status = std::system(cmd.c_str());
    RunResult r;
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = read_file(m_dir / "stdout.txt");
    r.err = read_file(m_dir / "stderr.txt");
    fs::remove(m_dir / "stdout.txt");
    fs::remove(m_dir / "stderr.txt");
    return r;
  }

  // Every file under the test folder other than the inputs.
  std::vector<std::string> outputs() const {
    std::vector<std::string> files;
    for (const auto& e : fs::recursive_directory_iterator(m_dir)) {
      if (e.path().filename() == "lenses") continue;
      // Lexically: fs::relative follows links, and throws for a symbolic-link loop.
      const std::string rel = e.path().lexically_relative(m_dir).string();
      if (rel.rfind("lenses", 0) == 0 || rel == "scene.gltf" || rel.rfind("input", 0) == 0) continue;
      if (e.is_regular_file()) files.push_back(rel);
    }
    std::sort(files.begin(), files.end());
    return files;
  }

  fs::path m_dir;
};

struct ReadImage {
  int width = 0, height = 0, channels = 0;
  std::vector<float> pixels;
  std::unique_ptr<OIIO::ImageSpec> spec;
  float attr(const std::string& name) const { return spec->get_float_attribute(name, NAN); }
  std::string str(const std::string& name) const { return spec->get_string_attribute(name); }
  float centre() const { return pixels[(size_t(height / 2) * size_t(width) + size_t(width / 2)) * size_t(channels)]; }
};

ReadImage read_image(const fs::path& path) {
  auto in = OIIO::ImageInput::open(path.string());
  EXPECT_TRUE(in) << path << ": " << OIIO::geterror();
  ReadImage r;
  if (!in) return r;
  r.spec = std::make_unique<OIIO::ImageSpec>(in->spec());
  r.width = r.spec->width;
  r.height = r.spec->height;
  r.channels = r.spec->nchannels;
  r.pixels.resize(size_t(r.width) * size_t(r.height) * size_t(r.channels));
  in->read_image(0, 0, 0, r.channels, OIIO::TypeDesc::FLOAT, r.pixels.data());
  return r;
}

const std::string kTiny = " --resolution 32x24 --spp 2 --env 1 ";

}  // namespace
}  // namespace lr_cli_test
