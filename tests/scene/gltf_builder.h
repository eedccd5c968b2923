// Writes small glTF 2.0 files for tests, as .gltf + .bin, .gltf with a data URI, or .glb.
// JSON is assembled from strings: each top-level array holds the JSON objects verbatim.
#pragma once
#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

namespace lr::test {

constexpr int k_byte = 5120, k_ubyte = 5121, k_short = 5122, k_ushort = 5123, k_uint = 5125, k_float = 5126;

inline std::string base64(const std::vector<unsigned char>& d) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < d.size(); i += 3) {
    const uint32_t n = (uint32_t(d[i]) << 16) | (i + 1 < d.size() ? uint32_t(d[i + 1]) << 8 : 0) |
                       (i + 2 < d.size() ? uint32_t(d[i + 2]) : 0);
    out += t[(n >> 18) & 63];
    out += t[(n >> 12) & 63];
    out += i + 1 < d.size() ? t[(n >> 6) & 63] : '=';
    out += i + 2 < d.size() ? t[n & 63] : '=';
  }
  return out;
}

inline std::string join(const std::vector<std::string>& items) {
  std::string s;
  for (size_t i = 0; i < items.size(); ++i) s += (i ? "," : "") + items[i];
  return s;
}

struct GltfBuilder {
  std::vector<unsigned char> bin;
  std::vector<std::string> buffer_views, accessors, meshes, nodes, materials, textures, images, samplers, cameras,
      lights;
  std::vector<int> scene_nodes;
  std::vector<std::string> extensions_used, extensions_required;
  // Extra bytes declared in the buffer's byteLength beyond what views use (0 = exact).
  size_t declared_extra = 0;
  // Buffers after buffer 0 (the bin), as JSON objects verbatim.
  std::vector<std::string> extra_buffers;

  // Appends bytes (4-byte aligned) and a bufferView over them; returns the view index.
  int add_view(const void* data, size_t bytes, size_t stride = 0, size_t declared_length = 0) {
    while (bin.size() % 4) bin.push_back(0);
    const size_t offset = bin.size();
    bin.insert(bin.end(), static_cast<const unsigned char*>(data), static_cast<const unsigned char*>(data) + bytes);
    std::string v = "{\"buffer\":0,\"byteOffset\":" + std::to_string(offset) +
                    ",\"byteLength\":" + std::to_string(declared_length ? declared_length : bytes);
    if (stride) v += ",\"byteStride\":" + std::to_string(stride);
    buffer_views.push_back(v + "}");
    return int(buffer_views.size() - 1);
  }
  template <class T>
  int add_view(const std::vector<T>& v, size_t stride = 0) {
    return add_view(v.data(), v.size() * sizeof(T), stride);
  }
  // Returns the accessor index; `extra` is appended verbatim (e.g. ",\"normalized\":true").
  int add_accessor(int view, int component_type, size_t count, const std::string& type, const std::string& extra = "",
                   size_t byte_offset = 0) {
    std::string a = "{";
    if (view >= 0) a += "\"bufferView\":" + std::to_string(view) + ",\"byteOffset\":" + std::to_string(byte_offset) + ",";
    a += "\"componentType\":" + std::to_string(component_type) + ",\"count\":" + std::to_string(count) + ",\"type\":\"" +
         type + "\"" + extra + "}";
    accessors.push_back(a);
    return int(accessors.size() - 1);
  }
  int add_floats(const std::vector<float>& v, const std::string& type, int per) {
    return add_accessor(add_view(v), k_float, v.size() / size_t(per), type);
  }
  // A mesh of one primitive; `attributes` like "\"POSITION\":0,\"NORMAL\":1".
  int add_mesh(const std::string& name, const std::string& attributes, int indices = -1, int material = -1,
               int mode = -1) {
    std::string p = "{\"attributes\":{" + attributes + "}";
    if (indices >= 0) p += ",\"indices\":" + std::to_string(indices);
    if (material >= 0) p += ",\"material\":" + std::to_string(material);
    if (mode >= 0) p += ",\"mode\":" + std::to_string(mode);
    meshes.push_back("{\"name\":\"" + name + "\",\"primitives\":[" + p + "}]}");
    return int(meshes.size() - 1);
  }
  int add_node(const std::string& json_fields, bool root = true) {
    nodes.push_back("{" + json_fields + "}");
    if (root) scene_nodes.push_back(int(nodes.size() - 1));
    return int(nodes.size() - 1);
  }

  std::string json(const std::string& buffer_uri, bool glb = false) const {
    auto arr = [](const char* key, const std::vector<std::string>& v) {
      return v.empty() ? std::string() : ",\"" + std::string(key) + "\":[" + join(v) + "]";
    };
    std::string scene_list;
    for (size_t i = 0; i < scene_nodes.size(); ++i) scene_list += (i ? "," : "") + std::to_string(scene_nodes[i]);
    std::string s = "{\"asset\":{\"version\":\"2.0\"},\"scene\":0,\"scenes\":[{\"nodes\":[" + scene_list + "]}]";
    s += arr("nodes", nodes) + arr("meshes", meshes) + arr("accessors", accessors) + arr("bufferViews", buffer_views);
    s += arr("materials", materials) + arr("textures", textures) + arr("images", images) + arr("samplers", samplers);
    s += arr("cameras", cameras);
    if (!bin.empty()) {
      s += ",\"buffers\":[{\"byteLength\":" + std::to_string(bin.size() + declared_extra);
      if (!glb) s += ",\"uri\":\"" + buffer_uri + "\"";
      s += "}" + (extra_buffers.empty() ? "" : "," + join(extra_buffers)) + "]";
    }
    auto quoted = [](const std::vector<std::string>& v) {
      std::vector<std::string> q;
      for (const auto& x : v) q.push_back("\"" + x + "\"");
      return q;
    };
    if (!extensions_used.empty()) s += ",\"extensionsUsed\":[" + join(quoted(extensions_used)) + "]";
    if (!extensions_required.empty()) s += ",\"extensionsRequired\":[" + join(quoted(extensions_required)) + "]";
    if (!lights.empty()) s += ",\"extensions\":{\"KHR_lights_punctual\":{\"lights\":[" + join(lights) + "]}}";
    return s + "}";
  }

  // dir/name.gltf with the buffer in dir/name.bin.
  void write_gltf(const std::string& gltf_path, const std::string& bin_name) const {
    std::ofstream(gltf_path) << json(bin_name);
    const std::string bin_path = gltf_path.substr(0, gltf_path.find_last_of('/') + 1) + bin_name;
    std::ofstream(bin_path, std::ios::binary).write(reinterpret_cast<const char*>(bin.data()), std::streamsize(bin.size()));
  }
  void write_embedded(const std::string& gltf_path) const {
    std::ofstream(gltf_path) << json("data:application/octet-stream;base64," + base64(bin));
  }
  void write_glb(const std::string& path) const {
    std::string j = json("", true);
    while (j.size() % 4) j += ' ';
    std::vector<unsigned char> b = bin;
    while (b.size() % 4) b.push_back(0);
    const uint32_t total = uint32_t(12 + 8 + j.size() + (b.empty() ? 0 : 8 + b.size()));
    std::ofstream out(path, std::ios::binary);
    auto u32 = [&](uint32_t v) { out.write(reinterpret_cast<const char*>(&v), 4); };
    out.write("glTF", 4);
    u32(2);
    u32(total);
    u32(uint32_t(j.size()));
    u32(0x4E4F534A);  // "JSON"
    out.write(j.data(), std::streamsize(j.size()));
    if (!b.empty()) {
      u32(uint32_t(b.size()));
      u32(0x004E4942);  // "BIN\0"
      out.write(reinterpret_cast<const char*>(b.data()), std::streamsize(b.size()));
    }
  }
};

}  // namespace lr::test
