// KHR_draco_mesh_compression and EXT_meshopt_compression, decoded by the libraries the
// extensions were written for (Debian's libdraco-dev and libmeshoptimizer-dev).
#include "scene/gltf_compression.h"

#include <tiny_gltf.h>

#include <draco/compression/decode.h>
#include <meshoptimizer.h>
#include <nlohmann/json.hpp>

#include <climits>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#include "core/error.h"

namespace lr {
namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what) { throw InputError(FileLoc{path}, what); }

// A glTF integer property >= 0 (JSON numbers may arrive as doubles), or nullopt when absent.
std::optional<uint64_t> whole_number(const tinygltf::Value& obj, const char* key, const std::string& path,
                                     const std::string& what) {
  if (!obj.Has(key)) return std::nullopt;
  const tinygltf::Value& v = obj.Get(key);
  const double d = v.IsNumber() ? v.GetNumberAsDouble() : -1;
  if (!(d >= 0 && d <= 9007199254740992.0 && std::floor(d) == d))
    fail(path, what + ": " + key + " must be a non-negative integer");
  return uint64_t(d);
}

uint64_t required_number(const tinygltf::Value& obj, const char* key, const std::string& path, const std::string& what) {
  if (std::optional<uint64_t> n = whole_number(obj, key, path, what)) return *n;
  fail(path, what + ": " + key + " is missing");
}

std::string string_or(const tinygltf::Value& obj, const char* key, const std::string& fallback) {
  if (!obj.Has(key) || !obj.Get(key).IsString()) return fallback;
  return obj.Get(key).Get<std::string>();
}

uint32_t read_le32(const char* p) {
  const auto* b = reinterpret_cast<const unsigned char*>(p);
  return uint32_t(b[0]) | uint32_t(b[1]) << 8 | uint32_t(b[2]) << 16 | uint32_t(b[3]) << 24;
}

void append_le32(std::string& out, uint32_t v) {
  for (int i = 0; i < 4; ++i) out += char((v >> (8 * i)) & 0xff);
}

// ---- EXT_meshopt_compression ----

// The most bytes one compressed byte can decode to. The vertex codec spends at least 2 header
// bits on a group of 16 bytes (all zero), i.e. 64:1; the index codecs at least one byte per
// triangle (12 bytes of 32-bit indices) or per index (4 bytes). A declared count * byteStride
// above 64 times the compressed length cannot be a valid stream, and is refused before the
// output is allocated (a 300-byte file may declare a count of 2^31).
constexpr uint64_t kMaxMeshoptExpansion = 64;

struct MeshoptView {
  uint64_t buffer, byte_offset, byte_length, byte_stride, count;
  std::string mode, filter;
};

MeshoptView parse_meshopt_view(const tinygltf::Value& x, const std::string& path, const std::string& what) {
  if (!x.IsObject()) fail(path, what + ": must be an object");
  MeshoptView m;
  m.buffer = required_number(x, "buffer", path, what);
  m.byte_offset = whole_number(x, "byteOffset", path, what).value_or(0);
  m.byte_length = required_number(x, "byteLength", path, what);
  m.byte_stride = required_number(x, "byteStride", path, what);
  m.count = required_number(x, "count", path, what);
  m.mode = string_or(x, "mode", "");
  m.filter = string_or(x, "filter", "NONE");
  // The extension's constraints, which are also the decoders' preconditions (they assert).
  if (m.mode == "ATTRIBUTES") {
    if (m.byte_stride % 4 != 0 || m.byte_stride < 4 || m.byte_stride > 256)
      fail(path, what + ": byteStride " + std::to_string(m.byte_stride) +
                     " must be a multiple of 4 from 4 to 256 in mode ATTRIBUTES");
  } else if (m.mode == "TRIANGLES" || m.mode == "INDICES") {
    if (m.byte_stride != 2 && m.byte_stride != 4)
      fail(path, what + ": byteStride " + std::to_string(m.byte_stride) + " must be 2 or 4 in mode " + m.mode);
    if (m.mode == "TRIANGLES" && m.count % 3 != 0)
      fail(path, what + ": count " + std::to_string(m.count) + " is not a multiple of 3 in mode TRIANGLES");
  } else {
    fail(path, what + ": mode " + quote_input(m.mode) + " is not ATTRIBUTES, TRIANGLES or INDICES");
  }
  if (m.filter != "NONE") {
    if (m.mode != "ATTRIBUTES") fail(path, what + ": filter " + quote_input(m.filter) + " needs mode ATTRIBUTES");
    const bool fits = (m.filter == "OCTAHEDRAL" && (m.byte_stride == 4 || m.byte_stride == 8)) ||
                      (m.filter == "QUATERNION" && m.byte_stride == 8) || m.filter == "EXPONENTIAL";
    if (m.filter != "OCTAHEDRAL" && m.filter != "QUATERNION" && m.filter != "EXPONENTIAL")
      fail(path, what + ": filter " + quote_input(m.filter) + " is not NONE, OCTAHEDRAL, QUATERNION or EXPONENTIAL");
    if (!fits)
      fail(path, what + ": filter " + m.filter + " does not allow byteStride " + std::to_string(m.byte_stride));
  }
  return m;
}

std::vector<unsigned char> decode_meshopt(const MeshoptView& m, const unsigned char* src, const std::string& path,
                                          const std::string& what) {
  // count * byteStride, without overflow: byte_length is below 2^53, the bound below 2^59.
  const uint64_t bound = kMaxMeshoptExpansion * m.byte_length;
  if (m.count > bound / m.byte_stride)
    fail(path, what + ": count " + std::to_string(m.count) + " x byteStride " + std::to_string(m.byte_stride) +
                   " cannot be decoded from " + std::to_string(m.byte_length) + " compressed bytes");
  std::vector<unsigned char> out(size_t(m.count * m.byte_stride));
  const size_t count = size_t(m.count), stride = size_t(m.byte_stride), length = size_t(m.byte_length);
  int rc = 0;
  if (m.mode == "ATTRIBUTES") rc = meshopt_decodeVertexBuffer(out.data(), count, stride, src, length);
  else if (m.mode == "TRIANGLES") rc = meshopt_decodeIndexBuffer(out.data(), count, stride, src, length);
  else rc = meshopt_decodeIndexSequence(out.data(), count, stride, src, length);
  // meshoptimizer: -1 is a header byte it does not know, others a malformed stream.
  if (rc != 0)
    fail(path, what + ": the compressed data does not decode (" +
                   (rc == -1 ? std::string("unknown stream version: not meshopt data, or newer than this meshoptimizer")
                             : "malformed or truncated") +
                   ")");
  if (m.filter == "OCTAHEDRAL") meshopt_decodeFilterOct(out.data(), count, stride);
  else if (m.filter == "QUATERNION") meshopt_decodeFilterQuat(out.data(), count, stride);
  else if (m.filter == "EXPONENTIAL") meshopt_decodeFilterExp(out.data(), count, stride);
  return out;
}

// ---- KHR_draco_mesh_compression ----

// `count` elements of `n` components of one Draco attribute, converted to T (Draco converts
// and range-checks; a float attribute becomes an integer type only when it is normalised).
template <class T>
bool convert_attribute(const draco::PointAttribute& att, uint32_t count, int n, std::vector<unsigned char>* out) {
  out->resize(size_t(count) * size_t(n) * sizeof(T));
  T value[4];
  for (uint32_t i = 0; i < count; ++i) {
    if (!att.ConvertValue<T>(att.mapped_index(draco::PointIndex(i)), int8_t(n), value)) return false;
    std::memcpy(out->data() + size_t(i) * size_t(n) * sizeof(T), value, size_t(n) * sizeof(T));
  }
  return true;
}

bool convert_attribute(const draco::PointAttribute& att, int component_type, uint32_t count, int n,
                       std::vector<unsigned char>* out) {
  switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: return convert_attribute<int8_t>(att, count, n, out);
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return convert_attribute<uint8_t>(att, count, n, out);
    case TINYGLTF_COMPONENT_TYPE_SHORT: return convert_attribute<int16_t>(att, count, n, out);
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return convert_attribute<uint16_t>(att, count, n, out);
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: return convert_attribute<uint32_t>(att, count, n, out);
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return convert_attribute<float>(att, count, n, out);
    default: return false;
  }
}

// The faces as a triangle list of T; false when a face names a point the mesh does not have.
template <class T>
bool write_faces(const draco::Mesh& mesh, std::vector<unsigned char>* out) {
  out->resize(size_t(mesh.num_faces()) * 3 * sizeof(T));
  for (uint32_t f = 0; f < mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      const uint32_t point = mesh.face(draco::FaceIndex(f))[k].value();
      if (point >= mesh.num_points()) return false;
      const T v = T(point);
      std::memcpy(out->data() + (size_t(f) * 3 + size_t(k)) * sizeof(T), &v, sizeof(T));
    }
  return true;
}

}  // namespace

std::optional<std::string> prepare_for_tinygltf(std::string_view file, TinygltfWorkarounds* workarounds) {
  *workarounds = {};
  if (file.find("EXT_meshopt_compression") == std::string_view::npos &&
      file.find("KHR_draco_mesh_compression") == std::string_view::npos)
    return std::nullopt;
  const bool glb = file.size() >= 4 && file.substr(0, 4) == "glTF";
  std::string_view json = file;
  uint32_t glb_length = 0, json_length = 0;
  if (glb) {
    // glTF 2.0 §4.4: a 12-byte header (magic, version, length), then the JSON chunk.
    if (file.size() < 20) return std::nullopt;
    glb_length = read_le32(file.data() + 8);
    json_length = read_le32(file.data() + 12);
    if (read_le32(file.data() + 16) != 0x4E4F534A || json_length > file.size() - 20 || glb_length < 20 + uint64_t(json_length))
      return std::nullopt;
    json = file.substr(20, json_length);
  }
  nlohmann::json doc = nlohmann::json::parse(json.begin(), json.end(), nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded() || !doc.is_object()) return std::nullopt;
  // doc[k1][k2]..., or nullptr where a level is missing or not an object.
  auto find = [](nlohmann::json& from, std::initializer_list<const char*> keys) {
    nlohmann::json* x = &from;
    for (const char* key : keys) {
      if (!x->is_object() || !x->contains(key)) return static_cast<nlohmann::json*>(nullptr);
      x = &(*x)[key];
    }
    return x;
  };
  if (nlohmann::json* buffers = find(doc, {"buffers"}); buffers && buffers->is_array())
    for (size_t i = 0; i < buffers->size(); ++i) {
      nlohmann::json& b = (*buffers)[i];
      const nlohmann::json* fallback = find(b, {"extensions", "EXT_meshopt_compression", "fallback"});
      if (fallback == nullptr || *fallback != true) continue;
      b["uri"] = "data:application/octet-stream;base64,AA==";
      b["byteLength"] = 1;
      workarounds->meshopt_fallbacks.push_back(int(i));
    }
  if (nlohmann::json* meshes = find(doc, {"meshes"}); meshes && meshes->is_array())
    for (size_t m = 0; m < meshes->size() && m <= INT_MAX; ++m) {
      nlohmann::json* prims = find((*meshes)[m], {"primitives"});
      if (prims == nullptr || !prims->is_array()) continue;
      for (size_t p = 0; p < prims->size() && p <= INT_MAX; ++p) {
        nlohmann::json& prim = (*prims)[p];
        const nlohmann::json* indices = find(prim, {"indices"});
        if (!find(prim, {"extensions", "KHR_draco_mesh_compression"}) || !indices || !indices->is_number_unsigned() ||
            indices->get<uint64_t>() > INT_MAX)
          continue;
        workarounds->draco_indices.push_back({int(m), int(p), int(indices->get<uint64_t>())});
        prim.erase("indices");
      }
    }
  if (workarounds->meshopt_fallbacks.empty() && workarounds->draco_indices.empty()) return std::nullopt;
  std::string text = doc.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  if (!glb) return text;
  while (text.size() % 4) text += ' ';  // chunks end on 4-byte boundaries, JSON padded with spaces
  const uint64_t length = uint64_t(glb_length) - json_length + text.size();
  if (length > std::numeric_limits<uint32_t>::max()) return std::nullopt;
  std::string out(file.substr(0, 8));
  append_le32(out, uint32_t(length));
  append_le32(out, uint32_t(text.size()));
  append_le32(out, 0x4E4F534A);  // "JSON"
  out += text;
  out += file.substr(20 + size_t(json_length));
  return out;
}

void restore_after_tinygltf(tinygltf::Model& model, const TinygltfWorkarounds& workarounds) {
  for (const int b : workarounds.meshopt_fallbacks)
    if (size_t(b) < model.buffers.size()) model.buffers[size_t(b)].data.clear();
  for (const auto& d : workarounds.draco_indices)
    if (size_t(d.mesh) < model.meshes.size() && size_t(d.primitive) < model.meshes[size_t(d.mesh)].primitives.size())
      model.meshes[size_t(d.mesh)].primitives[size_t(d.primitive)].indices = d.accessor;
}

void decode_meshopt_views(tinygltf::Model& model, const std::string& path) {
  const size_t file_buffers = model.buffers.size();
  for (size_t i = 0; i < model.bufferViews.size(); ++i) {
    tinygltf::BufferView& view = model.bufferViews[i];
    const auto ext = view.extensions.find("EXT_meshopt_compression");
    if (ext == view.extensions.end()) continue;
    const std::string what = "bufferView " + std::to_string(i) + " EXT_meshopt_compression";
    const MeshoptView m = parse_meshopt_view(ext->second, path, what);
    if (m.buffer >= file_buffers) fail(path, what + ": buffer " + std::to_string(m.buffer) + " does not exist");
    const std::vector<unsigned char>& src = model.buffers[size_t(m.buffer)].data;
    if (m.byte_offset > src.size() || m.byte_length > src.size() - m.byte_offset)
      fail(path, what + ": bytes " + std::to_string(m.byte_offset) + " to " + std::to_string(m.byte_offset + m.byte_length) +
                     " run past the end of buffer " + std::to_string(m.buffer) + " (" + std::to_string(src.size()) +
                     " bytes)");
    std::vector<unsigned char> decoded = decode_meshopt(m, src.data() + m.byte_offset, path, what);
    if (view.byteLength > decoded.size())
      fail(path, what + ": the view's byteLength " + std::to_string(view.byteLength) + " is more than the " +
                     std::to_string(decoded.size()) + " bytes count x byteStride decodes to");
    tinygltf::Buffer out;
    out.data = std::move(decoded);
    model.buffers.push_back(std::move(out));
    view.buffer = int(model.buffers.size() - 1);
    view.byteOffset = 0;
  }
}

DecodedAccessors decode_draco_primitive(const tinygltf::Model& model, const tinygltf::Primitive& primitive,
                                        const std::string& path, const std::string& primitive_what) {
  const std::string what = primitive_what + " KHR_draco_mesh_compression";
  const tinygltf::Value& x = primitive.extensions.at("KHR_draco_mesh_compression");
  if (!x.IsObject()) fail(path, what + ": must be an object");
  const uint64_t view_index = required_number(x, "bufferView", path, what);
  if (view_index >= model.bufferViews.size())
    fail(path, what + ": bufferView " + std::to_string(view_index) + " does not exist");
  const tinygltf::BufferView& view = model.bufferViews[size_t(view_index)];
  if (!x.Has("attributes") || !x.Get("attributes").IsObject()) fail(path, what + ": attributes must be an object");
  const tinygltf::Value& ids = x.Get("attributes");

  draco::DecoderBuffer stream;
  stream.Init(reinterpret_cast<const char*>(model.buffers[size_t(view.buffer)].data.data() + view.byteOffset),
              view.byteLength);
  draco::Decoder decoder;
  auto decoded = decoder.DecodeMeshFromBuffer(&stream);
  if (!decoded.ok())
    fail(path, what + ": the Draco stream in bufferView " + std::to_string(view_index) +
                   " does not decode (Draco: " + decoded.status().error_msg_string() + ")");
  const draco::Mesh& mesh = *decoded.value();

  DecodedAccessors out;
  for (const std::string& name : ids.Keys()) {
    const std::string aw = what + " " + quote_input(name);
    const auto attribute = primitive.attributes.find(name);
    if (attribute == primitive.attributes.end()) fail(path, aw + ": the primitive has no such attribute");
    const int accessor = attribute->second;
    if (accessor < 0 || size_t(accessor) >= model.accessors.size())
      fail(path, aw + ": accessor " + std::to_string(accessor) + " does not exist");
    const tinygltf::Accessor& a = model.accessors[size_t(accessor)];
    const uint64_t id = required_number(ids, name.c_str(), path, what);
    const draco::PointAttribute* att = id <= UINT32_MAX ? mesh.GetAttributeByUniqueId(uint32_t(id)) : nullptr;
    if (att == nullptr) fail(path, aw + ": the Draco mesh has no attribute " + std::to_string(id));
    // A glTF accessor holds integers or floats; Draco's booleans would be read as C++ bool,
    // whose bytes other than 0 and 1 are undefined behaviour (a fuzzed stream has them).
    if (att->data_type() == draco::DT_BOOL)
      fail(path, aw + ": Draco attribute " + std::to_string(id) + " holds booleans, which no glTF accessor can");
    const int n = tinygltf::GetNumComponentsInType(uint32_t(a.type));
    if (n < 1 || n > 4 || att->num_components() != n)
      fail(path, aw + ": Draco attribute " + std::to_string(id) + " has " + std::to_string(att->num_components()) +
                     " components, accessor " + std::to_string(accessor) + " " + std::to_string(n));
    if (a.count != mesh.num_points())
      fail(path, aw + ": accessor " + std::to_string(accessor) + " has count " + std::to_string(a.count) +
                     ", the Draco mesh " + std::to_string(mesh.num_points()) + " points");
    if (!convert_attribute(*att, a.componentType, mesh.num_points(), n, &out[accessor]))
      fail(path, aw + ": Draco attribute " + std::to_string(id) + " does not convert to accessor " +
                     std::to_string(accessor) + "'s componentType " + std::to_string(a.componentType));
  }

  // The faces are the primitive's indices (the extension requires an indices accessor).
  if (primitive.indices < 0 || size_t(primitive.indices) >= model.accessors.size())
    fail(path, what + ": the primitive needs an indices accessor");
  const tinygltf::Accessor& ia = model.accessors[size_t(primitive.indices)];
  if (ia.count != size_t(mesh.num_faces()) * 3)
    fail(path, what + ": indices accessor " + std::to_string(primitive.indices) + " has count " +
                   std::to_string(ia.count) + ", the Draco mesh " + std::to_string(mesh.num_faces()) + " triangles");
  const uint64_t largest = ia.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE    ? UINT8_MAX
                           : ia.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT ? UINT16_MAX
                           : ia.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT   ? UINT32_MAX
                                                                                         : 0;
  if (largest == 0)
    fail(path, what + ": indices accessor " + std::to_string(primitive.indices) + " has componentType " +
                   std::to_string(ia.componentType) + ", not an unsigned integer type");
  if (mesh.num_points() > 0 && mesh.num_points() - 1 > largest)
    fail(path, what + ": the Draco mesh's " + std::to_string(mesh.num_points()) +
                   " points do not fit the indices' componentType " + std::to_string(ia.componentType));
  std::vector<unsigned char>& indices = out[primitive.indices];
  const bool faces_ok = largest == UINT8_MAX    ? write_faces<uint8_t>(mesh, &indices)
                        : largest == UINT16_MAX ? write_faces<uint16_t>(mesh, &indices)
                                                : write_faces<uint32_t>(mesh, &indices);
  if (!faces_ok) fail(path, what + ": a face of the Draco mesh names a point it does not have");
  return out;
}

}  // namespace lr
