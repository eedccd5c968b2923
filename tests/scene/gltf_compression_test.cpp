// Compressed glTF meshes (issue 23): KHR_draco_mesh_compression and EXT_meshopt_compression.
// The compressed files are written here with the libraries' own encoders, losslessly (Draco's
// sequential encoding without quantization, meshopt's codecs without filters), so the loaded
// meshes and the rendered images must equal those of the same file uncompressed, bit for bit.
// The lossy meshopt filters are checked against the original values within their
// quantisation; corrupt and truncated streams are an InputError naming the file.
#include <gtest/gtest.h>

#include <draco/compression/encode.h>
#include <draco/mesh/mesh.h>
#include <meshoptimizer.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "../render/test_scenes.h"
#include "core/error.h"
#include "render/renderer.h"
#include "scene/accel.h"
#include "scene/load_gltf.h"
#include "gltf_builder.h"
#include "temp_dir.h"

namespace lr {
namespace {

using test::GltfBuilder;
using test::k_float;
using test::k_ushort;
using test::TempDir;

// A 7 x 7 grid bent into a smooth bump, with its analytic normals, uvs and RGBA colours.
struct TestMesh {
  std::vector<float> positions, normals, uvs, colors;
  std::vector<uint16_t> indices;
  size_t count = 0;
};

TestMesh bump() {
  TestMesh m;
  const int n = 7;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const float x = -1 + 2.0f * float(i) / (n - 1), z = -1 + 2.0f * float(j) / (n - 1);
      const float y = 0.4f * std::cos(1.3f * x) * std::cos(1.3f * z);
      const float dx = -0.52f * std::sin(1.3f * x) * std::cos(1.3f * z);
      const float dz = -0.52f * std::cos(1.3f * x) * std::sin(1.3f * z);
      const float len = std::sqrt(dx * dx + 1 + dz * dz);
      m.positions.insert(m.positions.end(), {x, y, z});
      m.normals.insert(m.normals.end(), {-dx / len, 1 / len, -dz / len});
      m.uvs.insert(m.uvs.end(), {(x + 1) / 2, (z + 1) / 2});
      m.colors.insert(m.colors.end(), {0.3f + 0.35f * (x + 1), 0.5f, 0.3f + 0.35f * (z + 1), 1});
    }
  for (int j = 0; j + 1 < n; ++j)
    for (int i = 0; i + 1 < n; ++i) {
      const uint16_t a = uint16_t(j * n + i), b = uint16_t(a + 1), c = uint16_t(a + n), d = uint16_t(c + 1);
      m.indices.insert(m.indices.end(), {a, c, b, b, c, d});
    }
  m.count = size_t(n * n);
  return m;
}

std::string attributes_json(int pos, int nrm, int uv, int col) {
  return "\"POSITION\":" + std::to_string(pos) + ",\"NORMAL\":" + std::to_string(nrm) +
         ",\"TEXCOORD_0\":" + std::to_string(uv) + ",\"COLOR_0\":" + std::to_string(col);
}

// The scene around the mesh: a white material (the vertex colours tint it), a directional
// light; `primitive` is the mesh's one primitive as JSON.
void add_scene(GltfBuilder& b, const std::string& primitive) {
  b.materials.push_back(R"({"pbrMetallicRoughness":{"baseColorFactor":[1,1,1,1],"metallicFactor":0,"roughnessFactor":0.6}})");
  b.meshes.push_back(R"({"name":"bump","primitives":[)" + primitive + "]}");
  b.add_node("\"mesh\":0");
  b.lights.push_back(R"({"type":"directional","intensity":3})");
  b.add_node(R"("rotation":[-0.3826834,0.2,0,0.9],"extensions":{"KHR_lights_punctual":{"light":0}})");
  b.extensions_used = {"KHR_lights_punctual"};
}

GltfBuilder uncompressed(const TestMesh& m) {
  GltfBuilder b;
  const int pos = b.add_floats(m.positions, "VEC3", 3), nrm = b.add_floats(m.normals, "VEC3", 3);
  const int uv = b.add_floats(m.uvs, "VEC2", 2), col = b.add_floats(m.colors, "VEC4", 4);
  const int ind = b.add_accessor(b.add_view(m.indices), k_ushort, m.indices.size(), "SCALAR");
  add_scene(b, "{\"attributes\":{" + attributes_json(pos, nrm, uv, col) + "},\"indices\":" + std::to_string(ind) +
                   ",\"material\":0}");
  return b;
}

// ---- Draco ----

struct DracoStream {
  std::vector<unsigned char> bytes;
  int ids[4];  // unique ids of POSITION, NORMAL, TEX_COORD, COLOR
};

// boolean_normals: NORMAL as Draco booleans, each byte 2 (what a corrupted stream can hold;
// not a valid C++ bool).
DracoStream draco_encode(const TestMesh& m, bool boolean_normals = false) {
  draco::Mesh mesh;
  mesh.set_num_points(uint32_t(m.count));
  auto add = [&](draco::GeometryAttribute::Type type, const std::vector<float>& v, int components) {
    draco::GeometryAttribute ga;
    ga.Init(type, nullptr, uint8_t(components), draco::DT_FLOAT32, false, int64_t(sizeof(float)) * components, 0);
    const int att = mesh.AddAttribute(ga, true, uint32_t(m.count));
    for (size_t i = 0; i < m.count; ++i)
      mesh.attribute(att)->SetAttributeValue(draco::AttributeValueIndex(uint32_t(i)), &v[size_t(components) * i]);
    return int(mesh.attribute(att)->unique_id());
  };
  auto add_booleans = [&](draco::GeometryAttribute::Type type, int components) {
    draco::GeometryAttribute ga;
    ga.Init(type, nullptr, uint8_t(components), draco::DT_BOOL, false, int64_t(components), 0);
    const int att = mesh.AddAttribute(ga, true, uint32_t(m.count));
    const uint8_t bytes[4] = {2, 2, 2, 2};
    for (size_t i = 0; i < m.count; ++i)
      mesh.attribute(att)->SetAttributeValue(draco::AttributeValueIndex(uint32_t(i)), bytes);
    return int(mesh.attribute(att)->unique_id());
  };
  DracoStream out;
  out.ids[0] = add(draco::GeometryAttribute::POSITION, m.positions, 3);
  out.ids[1] = boolean_normals ? add_booleans(draco::GeometryAttribute::NORMAL, 3)
                               : add(draco::GeometryAttribute::NORMAL, m.normals, 3);
  out.ids[2] = add(draco::GeometryAttribute::TEX_COORD, m.uvs, 2);
  out.ids[3] = add(draco::GeometryAttribute::COLOR, m.colors, 4);
  for (size_t t = 0; t < m.indices.size(); t += 3)
    mesh.AddFace(draco::Mesh::Face{{draco::PointIndex(m.indices[t]), draco::PointIndex(m.indices[t + 1]),
                                    draco::PointIndex(m.indices[t + 2])}});
  // Sequential encoding keeps the points and faces in order; without quantization every
  // attribute is stored as it is.
  draco::Encoder encoder;
  encoder.SetEncodingMethod(draco::MESH_SEQUENTIAL_ENCODING);
  draco::EncoderBuffer buffer;
  const draco::Status status = encoder.EncodeMeshToBuffer(mesh, &buffer);
  EXPECT_TRUE(status.ok()) << status.error_msg_string();
  out.bytes.assign(buffer.data(), buffer.data() + buffer.size());
  return out;
}

// The mesh as gltf-pipeline writes it: accessors without bufferViews, the stream in a view
// of its own named by the primitive's extension. `count_override` > 0 replaces POSITION's count.
GltfBuilder draco_gltf(const TestMesh& m, const std::vector<unsigned char>& stream, const int ids[4],
                       size_t position_count = 0) {
  GltfBuilder b;
  const int pos = b.add_accessor(-1, k_float, position_count ? position_count : m.count, "VEC3");
  const int nrm = b.add_accessor(-1, k_float, m.count, "VEC3");
  const int uv = b.add_accessor(-1, k_float, m.count, "VEC2");
  const int col = b.add_accessor(-1, k_float, m.count, "VEC4");
  const int ind = b.add_accessor(-1, k_ushort, m.indices.size(), "SCALAR");
  const int view = b.add_view(stream.data(), stream.size());
  const std::string ext = "{\"KHR_draco_mesh_compression\":{\"bufferView\":" + std::to_string(view) +
                          ",\"attributes\":{" + attributes_json(ids[0], ids[1], ids[2], ids[3]) + "}}}";
  add_scene(b, "{\"attributes\":{" + attributes_json(pos, nrm, uv, col) + "},\"indices\":" + std::to_string(ind) +
                   ",\"material\":0,\"extensions\":" + ext + "}");
  b.extensions_used.push_back("KHR_draco_mesh_compression");
  b.extensions_required = {"KHR_draco_mesh_compression"};
  return b;
}

// ---- meshopt ----

// Appends `bytes` to the builder's buffer 0 (4-byte aligned); returns their offset.
size_t append(GltfBuilder& b, const std::vector<unsigned char>& bytes) {
  while (b.bin.size() % 4) b.bin.push_back(0);
  const size_t offset = b.bin.size();
  b.bin.insert(b.bin.end(), bytes.begin(), bytes.end());
  return offset;
}

std::vector<unsigned char> encode_vertices(const void* data, size_t count, size_t stride) {
  std::vector<unsigned char> out(meshopt_encodeVertexBufferBound(count, stride));
  out.resize(meshopt_encodeVertexBuffer(out.data(), out.size(), data, count, stride));
  return out;
}

// gltfpack's layout: compressed bytes in buffer 0, every view in buffer 1, a fallback without
// data. Each view is {compressed offset, compressed length, decoded offset in the fallback}.
struct MeshoptFile {
  GltfBuilder b;
  size_t fallback_length = 0;

  int add_view(const std::vector<unsigned char>& compressed, size_t count, size_t stride, const std::string& mode,
               const std::string& filter = "NONE", int compressed_length = -1) {
    const size_t offset = append(b, compressed);
    while (fallback_length % 4) ++fallback_length;
    const std::string length = std::to_string(compressed_length >= 0 ? size_t(compressed_length) : compressed.size());
    std::string v = "{\"buffer\":1,\"byteOffset\":" + std::to_string(fallback_length) +
                    ",\"byteLength\":" + std::to_string(count * stride);
    if (mode == "ATTRIBUTES") v += ",\"byteStride\":" + std::to_string(stride);
    v += ",\"extensions\":{\"EXT_meshopt_compression\":{\"buffer\":0,\"byteOffset\":" + std::to_string(offset) +
         ",\"byteLength\":" + length + ",\"byteStride\":" + std::to_string(stride) + ",\"count\":" +
         std::to_string(count) + ",\"mode\":\"" + mode + "\"" +
         (filter == "NONE" ? std::string() : ",\"filter\":\"" + filter + "\"") + "}}}";
    b.buffer_views.push_back(v);
    fallback_length += count * stride;
    return int(b.buffer_views.size() - 1);
  }
  void finish() {
    b.extra_buffers = {"{\"byteLength\":" + std::to_string(fallback_length) +
                       ",\"extensions\":{\"EXT_meshopt_compression\":{\"fallback\":true}}}"};
    b.extensions_used.push_back("EXT_meshopt_compression");
    b.extensions_required = {"EXT_meshopt_compression"};
  }
};

// The mesh with positions and normals interleaved in one view (stride 24), uvs and colours in
// views of their own, indices as a triangle stream (TRIANGLES) or an index sequence (INDICES).
MeshoptFile meshopt_gltf(const TestMesh& m, const std::string& index_mode, int truncate_vertices_to = -1) {
  MeshoptFile f;
  std::vector<float> interleaved;
  for (size_t i = 0; i < m.count; ++i) {
    interleaved.insert(interleaved.end(), m.positions.begin() + ptrdiff_t(3 * i), m.positions.begin() + ptrdiff_t(3 * i + 3));
    interleaved.insert(interleaved.end(), m.normals.begin() + ptrdiff_t(3 * i), m.normals.begin() + ptrdiff_t(3 * i + 3));
  }
  const int pn = f.add_view(encode_vertices(interleaved.data(), m.count, 24), m.count, 24, "ATTRIBUTES", "NONE",
                            truncate_vertices_to);
  const int uvv = f.add_view(encode_vertices(m.uvs.data(), m.count, 8), m.count, 8, "ATTRIBUTES");
  const int colv = f.add_view(encode_vertices(m.colors.data(), m.count, 16), m.count, 16, "ATTRIBUTES");
  const std::vector<unsigned> idx(m.indices.begin(), m.indices.end());
  std::vector<unsigned char> ic;
  if (index_mode == "TRIANGLES") {
    ic.resize(meshopt_encodeIndexBufferBound(idx.size(), m.count));
    ic.resize(meshopt_encodeIndexBuffer(ic.data(), ic.size(), idx.data(), idx.size()));
  } else {
    ic.resize(meshopt_encodeIndexSequenceBound(idx.size(), m.count));
    ic.resize(meshopt_encodeIndexSequence(ic.data(), ic.size(), idx.data(), idx.size()));
  }
  const int iv = f.add_view(ic, idx.size(), 2, index_mode);
  GltfBuilder& b = f.b;
  const int pos = b.add_accessor(pn, k_float, m.count, "VEC3");
  const int nrm = b.add_accessor(pn, k_float, m.count, "VEC3", "", 12);
  const int uv = b.add_accessor(uvv, k_float, m.count, "VEC2");
  const int col = b.add_accessor(colv, k_float, m.count, "VEC4");
  const int ind = b.add_accessor(iv, k_ushort, m.indices.size(), "SCALAR");
  add_scene(b, "{\"attributes\":{" + attributes_json(pos, nrm, uv, col) + "},\"indices\":" + std::to_string(ind) +
                   ",\"material\":0}");
  f.finish();
  return f;
}

// ---- comparisons ----

template <class T>
bool same_bytes(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

void expect_same_meshes(const Scene& a, const Scene& b) {
  ASSERT_EQ(a.meshes.size(), 1u);
  ASSERT_EQ(b.meshes.size(), 1u);
  const Mesh &x = a.meshes[0], &y = b.meshes[0];
  EXPECT_EQ(x.positions.size(), 49u);
  EXPECT_TRUE(same_bytes(x.positions, y.positions));
  EXPECT_TRUE(same_bytes(x.normals, y.normals));
  EXPECT_TRUE(same_bytes(x.texcoords[0], y.texcoords[0]));
  EXPECT_TRUE(same_bytes(x.colors, y.colors));
  EXPECT_EQ(x.indices, y.indices);
}

ImageRgb render(Scene scene) {
  scene.environment.constant = {0.3f, 0.3f, 0.3f};
  const Accel accel(scene);
  const Camera camera = test::make_pinhole({0.4, 1.8, 2.4}, {0, 0, 0}, 0.55, 24, 24);
  RenderSettings rs;
  rs.width = rs.height = 24;
  rs.spp = 4;
  rs.max_depth = 3;
  rs.seed = 23;
  rs.quiet = true;
  rs.threads = 2;
  return render_image(accel, camera, rs).image;
}

void expect_same_image(const Scene& a, const Scene& b) {
  const ImageRgb x = render(a), y = render(b);
  ASSERT_EQ(x.pixels.size(), y.pixels.size());
  double sum = 0;
  for (const Rgb& p : x.pixels) sum += p.x + p.y + p.z;
  EXPECT_GT(sum, 0.1 * double(x.pixels.size()));  // the bump fills most of the frame, lit
  EXPECT_EQ(std::memcmp(x.pixels.data(), y.pixels.data(), x.pixels.size() * sizeof(Rgb)), 0);
}

std::string error_of(const std::string& path) {
  try {
    load_gltf(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(GltfDraco, DecodesToTheUncompressedMeshAndImageBitForBit) {
  TempDir dir("draco");
  const TestMesh m = bump();
  uncompressed(m).write_glb(dir.file("plain.glb"));
  const DracoStream d = draco_encode(m);
  ASSERT_FALSE(d.bytes.empty());
  GltfBuilder b = draco_gltf(m, d.bytes, d.ids);
  b.write_glb(dir.file("draco.glb"));
  b.write_embedded(dir.file("draco.gltf"));
  const Scene plain = load_gltf(dir.file("plain.glb"));
  for (const char* name : {"draco.glb", "draco.gltf"}) {
    SCOPED_TRACE(name);
    const Scene draco = load_gltf(dir.file(name));
    for (const std::string& w : draco.warnings) ADD_FAILURE() << w;
    expect_same_meshes(plain, draco);
  }
  expect_same_image(plain, load_gltf(dir.file("draco.glb")));
}

TEST(GltfDraco, CorruptOrMismatchedStreamsAreErrorsNamingTheFile) {
  TempDir dir("draco_bad");
  const TestMesh m = bump();
  const DracoStream d = draco_encode(m);
  const std::vector<unsigned char> half(d.bytes.begin(), d.bytes.begin() + ptrdiff_t(d.bytes.size() / 2));
  draco_gltf(m, half, d.ids).write_glb(dir.file("truncated.glb"));
  std::string e = error_of(dir.file("truncated.glb"));
  EXPECT_EQ(e.rfind(dir.file("truncated.glb") + ": mesh 0 'bump' primitive 0 KHR_draco_mesh_compression: the Draco "
                                                "stream in bufferView 0 does not decode (Draco: ", 0), 0u) << e;
  std::vector<unsigned char> junk = d.bytes;
  for (size_t i = 5; i < junk.size(); ++i) junk[i] = uint8_t(junk[i] * 37 + 11);
  draco_gltf(m, junk, d.ids).write_glb(dir.file("junk.glb"));
  e = error_of(dir.file("junk.glb"));
  EXPECT_NE(e.find(dir.file("junk.glb") + ": "), std::string::npos) << e;
  draco_gltf(m, {'D', 'R', 'A'}, d.ids).write_glb(dir.file("short.glb"));
  EXPECT_NE(error_of(dir.file("short.glb")).find("does not decode"), std::string::npos);
  // The accessor must describe what the stream holds.
  draco_gltf(m, d.bytes, d.ids, 50).write_glb(dir.file("count.glb"));
  e = error_of(dir.file("count.glb"));
  EXPECT_NE(e.find("'POSITION': accessor 0 has count 50, the Draco mesh 49 points"), std::string::npos) << e;
  const int wrong_ids[4] = {d.ids[0], d.ids[1], 17, d.ids[3]};
  draco_gltf(m, d.bytes, wrong_ids).write_glb(dir.file("id.glb"));
  e = error_of(dir.file("id.glb"));
  EXPECT_NE(e.find("'TEXCOORD_0': the Draco mesh has no attribute 17"), std::string::npos) << e;
  // Booleans (found by fuzz_gltf: Draco converts them by reading each byte as a C++ bool).
  const DracoStream booleans = draco_encode(m, true);
  draco_gltf(m, booleans.bytes, booleans.ids).write_glb(dir.file("bool.glb"));
  e = error_of(dir.file("bool.glb"));
  EXPECT_NE(e.find(dir.file("bool.glb") + ": mesh 0 'bump' primitive 0 KHR_draco_mesh_compression 'NORMAL': Draco "
                                          "attribute " + std::to_string(booleans.ids[1]) +
                   " holds booleans, which no glTF accessor can"),
            std::string::npos)
      << e;
}

TEST(GltfMeshopt, DecodesToTheUncompressedMeshAndImageBitForBit) {
  TempDir dir("meshopt");
  const TestMesh m = bump();
  const Scene plain = [&] {
    uncompressed(m).write_glb(dir.file("plain.glb"));
    return load_gltf(dir.file("plain.glb"));
  }();
  for (const std::string mode : {"TRIANGLES", "INDICES"}) {
    MeshoptFile f = meshopt_gltf(m, mode);
    f.b.write_glb(dir.file(mode + ".glb"));
    f.b.write_embedded(dir.file(mode + ".gltf"));
    for (const std::string ext : {".glb", ".gltf"}) {
      SCOPED_TRACE(mode + ext);
      const Scene s = load_gltf(dir.file(mode + ext));
      for (const std::string& w : s.warnings) ADD_FAILURE() << w;
      expect_same_meshes(plain, s);
    }
  }
  expect_same_image(plain, load_gltf(dir.file("TRIANGLES.glb")));
}

// The lossy filters against the values they encode: positions through EXPONENTIAL with a
// 20-bit mantissa shared by each vector (error below 2^-19 of its largest component, and
// every |component| here is at most 1), normals through OCTAHEDRAL in 8 bits (about 1/127 of
// the octahedron's side: under 2 degrees, 0.03 in each component).
TEST(GltfMeshopt, FiltersDecodeWithinTheirQuantisation) {
  TempDir dir("meshopt_filters");
  const TestMesh m = bump();
  MeshoptFile f;
  std::vector<unsigned char> exp(m.count * 12), oct(m.count * 4);
  meshopt_encodeFilterExp(exp.data(), m.count, 12, 20, m.positions.data());
  std::vector<float> n4;
  for (size_t i = 0; i < m.count; ++i) n4.insert(n4.end(), {m.normals[3 * i], m.normals[3 * i + 1], m.normals[3 * i + 2], 0});
  meshopt_encodeFilterOct(oct.data(), m.count, 4, 8, n4.data());
  const int pv = f.add_view(encode_vertices(exp.data(), m.count, 12), m.count, 12, "ATTRIBUTES", "EXPONENTIAL");
  const int nv = f.add_view(encode_vertices(oct.data(), m.count, 4), m.count, 4, "ATTRIBUTES", "OCTAHEDRAL");
  const int iv = f.b.add_view(m.indices);  // plain, in buffer 0
  GltfBuilder& b = f.b;
  const int pos = b.add_accessor(pv, k_float, m.count, "VEC3");
  const int nrm = b.add_accessor(nv, test::k_byte, m.count, "VEC3", ",\"normalized\":true");
  const int ind = b.add_accessor(iv, k_ushort, m.indices.size(), "SCALAR");
  add_scene(b, "{\"attributes\":{\"POSITION\":" + std::to_string(pos) + ",\"NORMAL\":" + std::to_string(nrm) +
                   "},\"indices\":" + std::to_string(ind) + ",\"material\":0}");
  f.finish();
  b.extensions_used.push_back("KHR_mesh_quantization");
  b.write_glb(dir.file("filters.glb"));
  const Scene s = load_gltf(dir.file("filters.glb"));
  ASSERT_EQ(s.meshes.size(), 1u);
  const Mesh& mesh = s.meshes[0];
  ASSERT_EQ(mesh.positions.size(), m.count);  // every vertex is used, in first-use order: map back
  std::vector<uint32_t> original(m.count);  // loaded vertex -> original vertex
  for (size_t k = 0; k < m.indices.size(); ++k) original[mesh.indices[k]] = m.indices[k];
  double worst_position = 0, worst_normal = 0;
  for (size_t v = 0; v < m.count; ++v) {
    const size_t o = original[v];
    for (int c = 0; c < 3; ++c) {
      worst_position = std::max(worst_position, double(std::fabs(mesh.positions[v][c] - m.positions[3 * o + size_t(c)])));
      worst_normal = std::max(worst_normal, double(std::fabs(mesh.normals[v][c] - m.normals[3 * o + size_t(c)])));
    }
  }
  EXPECT_LT(worst_position, std::ldexp(1.0, -19));
  EXPECT_GT(worst_position, 0);  // the filter did quantise (the test would not see a missing decode otherwise)
  EXPECT_LT(worst_normal, 0.03);
}

TEST(GltfMeshopt, CorruptStreamsAndBadViewsAreErrorsNamingTheFile) {
  TempDir dir("meshopt_bad");
  const TestMesh m = bump();
  // The positions' stream cut to 40 bytes (the view still names the whole count).
  meshopt_gltf(m, "TRIANGLES", 40).b.write_glb(dir.file("truncated.glb"));
  std::string e = error_of(dir.file("truncated.glb"));
  EXPECT_EQ(e, dir.file("truncated.glb") +
                   ": bufferView 0 EXT_meshopt_compression: the compressed data does not decode (malformed or truncated)");
  // A count no stream of that length can hold: refused before anything is allocated.
  MeshoptFile f = meshopt_gltf(m, "TRIANGLES");
  const std::string count = "\"count\":" + std::to_string(m.count);
  std::string& v0 = f.b.buffer_views[0];
  v0.replace(v0.find(count), count.size(), "\"count\":1000000000");
  f.b.write_glb(dir.file("huge.glb"));
  e = error_of(dir.file("huge.glb"));
  EXPECT_NE(e.find("bufferView 0 EXT_meshopt_compression: count 1000000000 x byteStride 24 cannot be decoded from"),
            std::string::npos) << e;
  // Strides the modes do not allow, and a filter on indices.
  f = meshopt_gltf(m, "TRIANGLES");
  std::string& v3 = f.b.buffer_views[3];
  v3.replace(v3.rfind("\"byteStride\":2"), 14, "\"byteStride\":3");
  f.b.write_glb(dir.file("stride.glb"));
  EXPECT_NE(error_of(dir.file("stride.glb")).find("bufferView 3 EXT_meshopt_compression: byteStride 3 must be 2 or 4"),
            std::string::npos);
  // A plain view in the fallback buffer, which holds no data.
  f = meshopt_gltf(m, "TRIANGLES");
  f.b.buffer_views.push_back("{\"buffer\":1,\"byteOffset\":0,\"byteLength\":8}");
  f.b.write_glb(dir.file("plain_view.glb"));
  e = error_of(dir.file("plain_view.glb"));
  EXPECT_NE(e.find("bufferView 4 is not compressed, but its buffer 1 is an EXT_meshopt_compression fallback"),
            std::string::npos) << e;
}

}  // namespace
}  // namespace lr
