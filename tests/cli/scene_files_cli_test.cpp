// Scene files as exporters write them, through the executable (issue 23): truncated
// textures, a camera that sees no light, --camera by the glTF camera's own name,
// --scene-scale on glTF, --efl, corrupt compressed meshes.
#include "cli/cli_support.h"

#include <OpenImageIO/imageio.h>

namespace lr_cli_test {
namespace {

// A white plane 20 m wide at z = -3 m and a black 1 m square at z = -2 m, seen by the camera
// node "rig" (camera "closeup") at the origin looking down -Z; every length times `units_per_m`
// (1000: the same scene written in millimetres).
std::string two_planes_gltf(double units_per_m) {
  const float u = float(units_per_m);
  const float positions[24] = {-10 * u, -10 * u, -3 * u, 10 * u, -10 * u, -3 * u, 10 * u, 10 * u, -3 * u, -10 * u, 10 * u, -3 * u,
                               -0.2f * u, -0.3f * u, -2 * u, 0.8f * u, -0.3f * u, -2 * u, 0.8f * u, 0.7f * u, -2 * u, -0.2f * u, 0.7f * u, -2 * u};
  const uint16_t indices[6] = {0, 1, 2, 0, 2, 3};
  std::string bytes(reinterpret_cast<const char*>(positions), sizeof positions);
  bytes.append(reinterpret_cast<const char*>(indices), sizeof indices);
  std::ostringstream s;
  s << R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0,1,2]}],)"
    << R"("nodes":[{"mesh":0},{"mesh":1},{"camera":0,"name":"rig"}],)"
    << R"("cameras":[{"name":"closeup","type":"perspective","perspective":{"yfov":0.7,"znear":0.01}}],)"
    << R"("materials":[{"pbrMetallicRoughness":{"baseColorFactor":[1,1,1,1],"metallicFactor":0}},)"
    << R"({"pbrMetallicRoughness":{"baseColorFactor":[0,0,0,1],"metallicFactor":0}}],)"
    << R"("meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":2,"material":0}]},)"
    << R"({"primitives":[{"attributes":{"POSITION":1},"indices":2,"material":1}]}],)"
    << R"("accessors":[{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3"},)"
    << R"({"bufferView":1,"componentType":5126,"count":4,"type":"VEC3"},)"
    << R"({"bufferView":2,"componentType":5123,"count":6,"type":"SCALAR"}],)"
    << R"("bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":48},{"buffer":0,"byteOffset":48,"byteLength":48},)"
    << R"({"buffer":0,"byteOffset":96,"byteLength":12}],)"
    << R"("buffers":[{"byteLength":108,"uri":"data:application/octet-stream;base64,)" << base64(bytes) << R"("}]})";
  return s.str();
}

// An OBJ quad in front of the camera textured with `texture`, and its material library.
void write_textured_quad(const fs::path& dir, const std::string& texture) {
  write_file(dir / "quad.obj", "mtllib quad.mtl\nv -5 -5 -3\nv 5 -5 -3\nv 5 5 -3\nv -5 5 -3\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
                               "usemtl tex\nf 1/1 2/2 3/3 4/4\n");
  write_file(dir / "quad.mtl", "newmtl tex\nKd 1 1 1\nmap_Kd " + texture + "\n");
}

// A 64 x 64 noisy RGB image in `format`'s file, then cut to half its bytes.
void write_truncated(const fs::path& path) {
  std::vector<unsigned char> texels(64 * 64 * 3);
  for (size_t i = 0; i < texels.size(); ++i) texels[i] = (unsigned char)((i * 2654435761u) >> 24);
  auto out = OIIO::ImageOutput::create(path.string());
  ASSERT_TRUE(out);
  ASSERT_TRUE(out->open(path.string(), OIIO::ImageSpec(64, 64, 3, OIIO::TypeDesc::UINT8)));
  ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, texels.data()));
  out->close();
  const std::string whole = read_file(path);
  write_file(path, whole.substr(0, whole.size() / 2));
}

TEST_F(Cli, TruncatedPngAndJpegTexturesExitTwoNamingTheFile) {
  for (const std::string name : {"cut.png", "cut.jpg"}) {
    write_truncated(m_dir / name);
    write_textured_quad(m_dir, name);
    RunResult r = run("--look-from 0,0,0 --look-at 0,0,-1 -o q.exr quad.obj" + kTiny);
    EXPECT_EQ(r.exit_code, 2) << name << ": " << r.err;
    EXPECT_NE(r.err.find(name), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("truncated or corrupt"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(m_dir / "q.exr"));
    r = run("--allow-missing-textures --look-from 0,0,0 --look-at 0,0,-1 -o q.exr quad.obj" + kTiny);
    EXPECT_EQ(r.exit_code, 0) << name << ": " << r.err;
    EXPECT_NE(r.err.find("warning:"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(name), std::string::npos) << r.err;
    fs::remove(m_dir / "q.exr");
    fs::remove(m_dir / "q.png");
  }
}

// A closed box around the camera hides --env: one warning after the render says so.
TEST_F(Cli, CameraThatSeesNoLightIsWarnedAfterTheRender) {
  std::string obj = "v -1 -1 -1\nv 1 -1 -1\nv 1 1 -1\nv -1 1 -1\nv -1 -1 1\nv 1 -1 1\nv 1 1 1\nv -1 1 1\n";
  obj += "f 1 2 3 4\nf 5 8 7 6\nf 1 5 6 2\nf 4 3 7 8\nf 1 4 8 5\nf 2 6 7 3\n";
  write_file(m_dir / "box.obj", obj);
  RunResult r = run("--look-from 0,0,0 --look-at 0,0,-1 --camera-model pinhole -o box.exr box.obj" + kTiny);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const size_t at = r.err.find("the camera sees no light");
  EXPECT_NE(at, std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("the camera sees no light", at + 1), std::string::npos) << r.err;  // once
  // The open scene: no such warning.
  r = run("--camera-model pinhole -o open.exr scene.gltf" + kTiny);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err.find("sees no light"), std::string::npos) << r.err;
}

TEST_F(Cli, CameraIsFoundByTheGltfCamerasOwnName) {
  write_file(m_dir / "planes.gltf", two_planes_gltf(1));
  RunResult by_camera = run("--camera closeup --camera-model pinhole -o a.exr planes.gltf" + kTiny);
  ASSERT_EQ(by_camera.exit_code, 0) << by_camera.err;
  RunResult by_node = run("--camera rig --camera-model pinhole -o b.exr planes.gltf" + kTiny);
  ASSERT_EQ(by_node.exit_code, 0) << by_node.err;
  EXPECT_EQ(read_image(m_dir / "a.exr").pixels, read_image(m_dir / "b.exr").pixels);
  const RunResult none = run("--camera wide planes.gltf" + kTiny);
  EXPECT_EQ(none.exit_code, 2);
  EXPECT_NE(none.err.find("0 'rig' (camera 'closeup')"), std::string::npos) << none.err;
}

// Mean absolute difference of two images' first channel.
double mean_difference(const ReadImage& a, const ReadImage& b) {
  EXPECT_EQ(a.pixels.size(), b.pixels.size());
  double sum = 0;
  for (size_t i = 0; i < a.pixels.size(); ++i) sum += std::abs(a.pixels[i] - b.pixels[i]);
  return sum / double(a.pixels.size());
}

// The same scene in millimetres: through the real lens focused at 2 m, only --scene-scale
// 0.001 brings it back to the metre version's image (the lens does not scale with it).
TEST_F(Cli, SceneScaleBringsAMillimetreGltfToTheMetreVersionsFraming) {
  write_file(m_dir / "m.gltf", two_planes_gltf(1));
  write_file(m_dir / "mm.gltf", two_planes_gltf(1000));
  const std::string common = " --camera rig --focus 2 --resolution 48x32 --spp 8 --env 1 --seed 3 ";
  ASSERT_EQ(run("-o m.exr m.gltf" + common).exit_code, 0);
  const RunResult scaled = run("--scene-scale 0.001 -o scaled.exr mm.gltf" + common);
  ASSERT_EQ(scaled.exit_code, 0) << scaled.err;
  ASSERT_EQ(run("-o raw.exr mm.gltf" + common).exit_code, 0);
  const ReadImage m = read_image(m_dir / "m.exr");
  const double d_scaled = mean_difference(m, read_image(m_dir / "scaled.exr"));
  const double d_raw = mean_difference(m, read_image(m_dir / "raw.exr"));
  double mean = 0;
  for (float v : m.pixels) mean += v;
  mean /= double(m.pixels.size());
  EXPECT_LT(d_scaled, 0.01 * mean);  // float rounding of the scaled vertices only
  EXPECT_GT(d_raw, 10 * d_scaled);
}

TEST_F(Cli, EflScalesTheLensToTheFocalLengthAsked) {
  RunResult r = run("--efl 35 --camera-model pinhole -o e.exr scene.gltf" + kTiny);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NEAR(read_image(m_dir / "e.exr").attr("lensrender:efl_mm"), 35.0, 35.0 * 1e-6);
  r = run("--lens-scale 2 --camera-model pinhole -o s.exr scene.gltf" + kTiny);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NEAR(read_image(m_dir / "s.exr").attr("lensrender:efl_mm"), 2 * 50.0, 1.0);  // dgauss: ~50 mm
  r = run("--efl 35 --lens-scale 2 scene.gltf" + kTiny);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  r = run("--efl -1 scene.gltf" + kTiny);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("--efl"), std::string::npos) << r.err;
}

// The 16 bytes of `stream` as a Draco mesh (KHR_draco_mesh_compression) or as meshopt
// vertices (EXT_meshopt_compression, with gltfpack's fallback buffer without data).
std::string compressed_quad_gltf(bool draco, const std::string& stream) {
  std::ostringstream s;
  s << R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],)";
  const std::string data = R"({"byteLength":16,"uri":"data:application/octet-stream;base64,)" + base64(stream) + "\"}";
  if (draco) {
    s << R"("meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1,)"
      << R"("extensions":{"KHR_draco_mesh_compression":{"bufferView":0,"attributes":{"POSITION":0}}}}]}],)"
      << R"("accessors":[{"componentType":5126,"count":4,"type":"VEC3"},{"componentType":5123,"count":6,"type":"SCALAR"}],)"
      << R"("bufferViews":[{"buffer":0,"byteLength":16}],"buffers":[)" << data << "],"
      << R"("extensionsUsed":["KHR_draco_mesh_compression"],"extensionsRequired":["KHR_draco_mesh_compression"]})";
  } else {
    s << R"("meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],)"
      << R"("accessors":[{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3"}],)"
      << R"("bufferViews":[{"buffer":1,"byteLength":48,"byteStride":12,"extensions":{"EXT_meshopt_compression":)"
      << R"({"buffer":0,"byteLength":16,"byteStride":12,"count":4,"mode":"ATTRIBUTES"}}}],)"
      << R"("buffers":[)" << data << R"(,{"byteLength":48,"extensions":{"EXT_meshopt_compression":{"fallback":true}}}],)"
      << R"("extensionsUsed":["EXT_meshopt_compression"],"extensionsRequired":["EXT_meshopt_compression"]})";
  }
  return s.str();
}

TEST_F(Cli, CorruptCompressedMeshesExitTwoNamingTheFile) {
  // Neither a Draco header nor meshopt's, then a meshopt header whose stream is cut short.
  const std::string junk = "not a mesh 12345", cut = std::string("\xa0") + std::string(15, '\x01');
  const struct {
    const char* file;
    bool draco;
    std::string stream;
    const char* says;
  } cases[] = {{"draco.gltf", true, junk, "the Draco stream in bufferView 0 does not decode"},
               {"meshopt.gltf", false, junk, "does not decode (unknown stream version"},
               {"cut.gltf", false, cut, "does not decode (malformed or truncated)"}};
  for (const auto& c : cases) {
    write_file(m_dir / c.file, compressed_quad_gltf(c.draco, c.stream));
    const RunResult r = run(std::string("--look-from 0,0,3 --look-at 0,0,0 -o q.exr ") + c.file + kTiny);
    EXPECT_EQ(r.exit_code, 2) << c.file << ": " << r.err;
    EXPECT_NE(r.err.find(std::string(c.file) + ": "), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(c.says), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(m_dir / "q.exr"));
  }
}

}  // namespace
}  // namespace lr_cli_test
