// glTF 2.0 through tinygltf. tinygltf parses JSON and buffers but trusts what it reads:
// accessor ranges, indices, node graphs and finite numbers are validated here, before any
// byte is interpreted, so a malformed file is an InputError and never a crash.
#include "scene/load_gltf.h"

// tinygltf's implementation is compiled into lr_scene (tinygltf_impl.cpp), without stb_image:
// images are decoded through OpenImageIO (our callback below), for the same formats as every
// other texture and one set of error messages.
#include <tiny_gltf.h>

#include <algorithm>
#include <exception>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "core/error.h"
#include "scene/gltf_compression.h"
#include "scene/tinygltf_impl.h"

namespace lr {
namespace {

namespace fs = std::filesystem;

// Percent-decoding of a relative URI (tinygltf does the same before opening the file).
std::string decode_uri(const std::string& uri) {
  std::string out;
  for (size_t i = 0; i < uri.size(); ++i) {
    if (uri[i] == '%' && i + 2 < uri.size() && std::isxdigit(static_cast<unsigned char>(uri[i + 1])) &&
        std::isxdigit(static_cast<unsigned char>(uri[i + 2]))) {
      out += char(std::stoi(uri.substr(i + 1, 2), nullptr, 16));
      i += 2;
    } else {
      out += uri[i];
    }
  }
  return out;
}

// Images are decoded only when a texture the scene uses needs them (a model's normal and
// occlusion maps, which lensrender does not use, would cost their decoded size): tinygltf's
// callback checks each header and keeps the file's bytes.
struct ImageContext {
  std::string gltf_path;
  std::string base_dir;
  std::map<int, std::vector<unsigned char>> encoded;  // by glTF image index
  std::map<int, std::string> names;                    // for messages
  std::string error;                                   // the InputError text of a bad image
  std::vector<std::string> files_read;                 // buffers and images, for Scene::files_read
};

// The largest external buffer or image file read (the glTF's own file too): far more than
// any scene lensrender renders, far less than what a uri naming a device could feed it.
constexpr uint64_t kMaxFileBytes = uint64_t(4) << 30;

// Reads a whole regular file; a directory, FIFO or device (which would never end, or block
// forever) and a file over kMaxFileBytes are refused with `why`.
bool read_regular_file(const std::string& path, std::vector<unsigned char>* out, std::string* why) {
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (ec || !fs::exists(status)) return *why = "file not found", false;
  if (!fs::is_regular_file(status)) return *why = "not a regular file", false;
  const uint64_t size = fs::file_size(path, ec);
  if (ec) return *why = "cannot read the file: " + ec.message(), false;
  if (size > kMaxFileBytes)
    return *why = "the file is " + std::to_string(size) + " bytes; lensrender reads at most " +
                  std::to_string(kMaxFileBytes) + " bytes per file",
           false;
  std::ifstream in(path, std::ios::binary);
  out->resize(size_t(size));
  if (size > 0) in.read(reinterpret_cast<char*>(out->data()), std::streamsize(size));
  if (!in || size_t(in.gcount()) != size) return *why = "cannot read the file", false;
  return true;
}

// tinygltf's file access for external buffers and images. Paths are used as written
// (tinygltf's default expands them with wordexp), only regular files are read, and only
// next to the glTF file: tinygltf also looks in the current directory, which has nothing
// to do with the scene.
bool file_exists(const std::string& abs_filename, void* user) {
  const auto* ctx = static_cast<const ImageContext*>(user);
  if (abs_filename.starts_with("./") && !ctx->base_dir.empty() && ctx->base_dir != ".") return false;
  std::error_code ec;
  return fs::exists(abs_filename, ec);
}
std::string expand_file_path(const std::string& path, void*) { return path; }
bool read_whole_file(std::vector<unsigned char>* out, std::string* err, const std::string& path, void* user) {
  std::string why;
  if (read_regular_file(path, out, &why)) {
    static_cast<ImageContext*>(user)->files_read.push_back(path);
    return true;
  }
  if (err) *err += why;
  return false;
}
bool write_whole_file(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
  if (err) *err += "lensrender does not write glTF files";
  return false;
}

std::string image_file(const ImageContext& ctx, const std::string& uri) {
  return (fs::path(ctx.base_dir) / decode_uri(uri)).lexically_normal().string();
}

// tinygltf's image callback. Images in bufferViews are left for later: their view is not yet
// validated (tinygltf hands us &buffer.data[byteOffset] without checking the length).
bool decode_image(tinygltf::Image* image, int index, std::string* err, std::string*, int, int,
                  const unsigned char* bytes, int size, void* user) {
  auto* ctx = static_cast<ImageContext*>(user);
  if (image->bufferView >= 0) return true;
  const std::string name =
      image->uri.empty() ? ctx->gltf_path + " (image " + std::to_string(index) + ")" : image_file(*ctx, image->uri);
  try {
    check_image_header(name, bytes, size_t(std::max(size, 0)));
    ctx->encoded[index].assign(bytes, bytes + std::max(size, 0));
    ctx->names[index] = name;
  } catch (const InputError& e) {
    ctx->error = e.what();
    if (err) *err += ctx->error + "\n";
    return false;
  }
  return true;
}

std::string trim_lines(const std::string& s) {
  std::string out;
  std::istringstream in(s);
  std::string line;
  while (std::getline(in, line)) {
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    if (line.empty()) continue;
    if (!out.empty()) out += "; ";
    out += line;
  }
  return out;
}

const char* mode_name(int mode) {
  switch (mode) {
    case TINYGLTF_MODE_POINTS: return "POINTS";
    case TINYGLTF_MODE_LINE: return "LINES";
    case TINYGLTF_MODE_LINE_LOOP: return "LINE_LOOP";
    case TINYGLTF_MODE_LINE_STRIP: return "LINE_STRIP";
    default: return "unknown";
  }
}

bool all_finite(const std::vector<double>& v) {
  return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

// glTF 2.0 §3.11, "Animation" table of normalized integer decoding: c / (2^(b-1) - 1) for
// signed (clamped at -1), c / (2^b - 1) for unsigned.
double read_component(const unsigned char* p, int type, bool normalized) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_FLOAT: { float f; std::memcpy(&f, p, 4); return f; }
    case TINYGLTF_COMPONENT_TYPE_BYTE: { int8_t c; std::memcpy(&c, p, 1); return normalized ? std::max(c / 127.0, -1.0) : c; }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: { uint8_t c = *p; return normalized ? c / 255.0 : c; }
    case TINYGLTF_COMPONENT_TYPE_SHORT: { int16_t c; std::memcpy(&c, p, 2); return normalized ? std::max(c / 32767.0, -1.0) : c; }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: { uint16_t c; std::memcpy(&c, p, 2); return normalized ? c / 65535.0 : c; }
    case TINYGLTF_COMPONENT_TYPE_INT: { int32_t c; std::memcpy(&c, p, 4); return c; }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: { uint32_t c; std::memcpy(&c, p, 4); return c; }
    default: return 0;
  }
}

int component_bytes(int type) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 2;
    case TINYGLTF_COMPONENT_TYPE_INT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return 4;
    default: return 0;
  }
}

int type_components(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR: return 1;
    case TINYGLTF_TYPE_VEC2: return 2;
    case TINYGLTF_TYPE_VEC3: return 3;
    case TINYGLTF_TYPE_VEC4: return 4;
    default: return 0;  // matrices are not read by this loader
  }
}

WrapMode wrap_mode(int gl) {
  switch (gl) {
    case TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE: return WrapMode::ClampToEdge;
    case TINYGLTF_TEXTURE_WRAP_MIRRORED_REPEAT: return WrapMode::MirroredRepeat;
    default: return WrapMode::Repeat;
  }
}

double number_or(const tinygltf::Value& obj, const char* key, double fallback) {
  if (!obj.IsObject() || !obj.Has(key)) return fallback;
  const tinygltf::Value& v = obj.Get(key);
  return v.IsNumber() ? v.GetNumberAsDouble() : fallback;
}

// The largest base colour or emission (times emissiveStrength) accepted.
constexpr double kMaxColourFactor = 1e30;

// Elements of an accessor without a bufferView (all zeros but its sparse values).
constexpr size_t kMaxUnbackedCount = size_t(1) << 24;

class GltfLoader {
 public:
  GltfLoader(const tinygltf::Model& model, ImageContext& images, const std::string& path, const LoadOptions& options)
      : m_model(model), m_images(images), m_options(options) {
    m_scene.path = path;
  }

  Scene load() {
    if (!(m_options.scene_scale_m > 0) || !std::isfinite(m_options.scene_scale_m))
      throw InputError::for_option("--scene-scale", "must be a positive number of metres per unit");
    check_extensions();
    check_buffer_views();
    for (size_t i = 0; i < m_model.materials.size(); ++i) m_scene.materials.push_back(convert_material(int(i)));
    warn_unmodelled();
    if (m_basisu_only > 0)
      warn("KHR_texture_basisu (KTX2) images cannot be decoded: " + std::to_string(m_basisu_only) +
           " texture use" + (m_basisu_only == 1 ? "" : "s") + " without a PNG or JPEG fallback left out");
    m_mesh_map.assign(m_model.meshes.size(), {});
    m_mesh_done.assign(m_model.meshes.size(), false);
    load_nodes();
    // A scene without lights is not an error here: the app warns when there is no --env either.
    if (m_scene.stats.triangles == 0) warn("the scene has no triangles");
    return std::move(m_scene);
  }

 private:
  [[noreturn]] void fail(const std::string& what) const { throw InputError(FileLoc{m_scene.path}, what); }
  void warn(const std::string& what) { m_scene.warnings.push_back(m_scene.path + ": " + what); }

  std::string label(const char* kind, int index, const std::string& name) const {
    std::string s = std::string(kind) + " " + std::to_string(index);
    if (!name.empty()) s += " '" + name + "'";
    return s;
  }
  std::string node_label(int i) const { return label("node", i, m_model.nodes[size_t(i)].name); }
  std::string mesh_label(int i) const { return label("mesh", i, m_model.meshes[size_t(i)].name); }
  std::string material_label(int i) const { return label("material", i, m_model.materials[size_t(i)].name); }

  // Extensions the file requires but lensrender cannot honour are an error naming them all;
  // ones it merely uses are a single warning (the asset still renders, without them).
  void check_extensions() {
    static const std::set<std::string> supported = {
        "KHR_texture_transform",        "KHR_materials_emissive_strength", "KHR_lights_punctual",
        "KHR_mesh_quantization",        "KHR_materials_transmission",      "KHR_materials_ior",
        "KHR_materials_volume",         "KHR_materials_specular",          "KHR_materials_unlit",
        "KHR_draco_mesh_compression",   "EXT_meshopt_compression",
        // Used: a texture falls back to its PNG/JPEG source, or one warning counts those
        // without (texture_for); required (no fallback): unsupported.
        "KHR_texture_basisu"};
    static const std::set<std::string> unavailable_when_required = {"KHR_texture_basisu"};
    // "extension A" or "extensions A, B" of `list` that lensrender lacks.
    auto unsupported = [&](const std::vector<std::string>& list, bool required) {
      std::vector<std::string> names;
      for (const std::string& ext : list)
        if ((!supported.count(ext) || (required && unavailable_when_required.count(ext))) &&
            std::find(names.begin(), names.end(), ext) == names.end())
          names.push_back(ext);
      std::string text = names.size() == 1 ? "extension " : "extensions ";
      for (size_t i = 0; i < names.size(); ++i) text += (i ? ", " : "") + names[i];
      return names.empty() ? std::string() : text;
    };
    if (const std::string r = unsupported(m_model.extensionsRequired, true); !r.empty())
      fail("requires " + r + ", which lensrender does not support");
    if (const std::string u = unsupported(m_model.extensionsUsed, false); !u.empty())
      warn("uses " + u + ", which lensrender ignores");
  }

  // "Buffers shorter than their views": checked for every view, used or not.
  void check_buffer_views() const {
    for (size_t i = 0; i < m_model.bufferViews.size(); ++i) {
      const tinygltf::BufferView& v = m_model.bufferViews[i];
      if (v.buffer < 0 || size_t(v.buffer) >= m_model.buffers.size())
        fail("bufferView " + std::to_string(i) + ": buffer " + std::to_string(v.buffer) + " does not exist");
      const tinygltf::Buffer& b = m_model.buffers[size_t(v.buffer)];
      const size_t size = b.data.size();
      if (size == 0 && v.byteLength > 0 && b.extensions.count("EXT_meshopt_compression"))
        fail("bufferView " + std::to_string(i) + " is not compressed, but its buffer " + std::to_string(v.buffer) +
             " is an EXT_meshopt_compression fallback, which lensrender does not read");
      if (v.byteOffset > size || v.byteLength > size - v.byteOffset)
        fail("bufferView " + std::to_string(i) + ": bytes " + std::to_string(v.byteOffset) + " to " +
             std::to_string(v.byteOffset + v.byteLength) + " run past the end of buffer " + std::to_string(v.buffer) +
             " (" + std::to_string(size) + " bytes)");
    }
  }

  // Start of `count` elements of `elem_size` bytes at `offset` into bufferView `view`,
  // `stride` apart; all of it checked to lie inside the view.
  const unsigned char* view_bytes(int view, size_t offset, size_t count, size_t elem_size, size_t stride,
                                  const std::string& what) const {
    if (view < 0 || size_t(view) >= m_model.bufferViews.size())
      fail(what + ": bufferView " + std::to_string(view) + " does not exist");
    const tinygltf::BufferView& v = m_model.bufferViews[size_t(view)];
    if (count > 0) {
      // count <= byteLength keeps the products below from overflowing.
      const bool fits = count <= v.byteLength && offset <= v.byteLength &&
                        (count - 1) * stride + elem_size <= v.byteLength - offset;
      if (!fits)
        fail(what + ": " + std::to_string(count) + " elements of " + std::to_string(elem_size) + " bytes (stride " +
             std::to_string(stride) + ") from byte " + std::to_string(offset) + " do not fit in bufferView " +
             std::to_string(view) + " (" + std::to_string(v.byteLength) + " bytes)");
    }
    return m_model.buffers[size_t(v.buffer)].data.data() + v.byteOffset + offset;
  }

  // An accessor as count * n_components doubles, sparse substitution applied. An accessor in
  // `decoded` (a KHR_draco_mesh_compression primitive's) is read from there, not its bufferView.
  std::vector<double> read_accessor(int index, int n_components, const std::string& what,
                                    const DecodedAccessors* decoded = nullptr) const {
    if (index < 0 || size_t(index) >= m_model.accessors.size())
      fail(what + ": accessor " + std::to_string(index) + " does not exist");
    const tinygltf::Accessor& a = m_model.accessors[size_t(index)];
    const std::string where = what + " (accessor " + std::to_string(index) + ")";
    const int comp_bytes = component_bytes(a.componentType);
    if (comp_bytes == 0) fail(where + ": invalid componentType " + std::to_string(a.componentType));
    if (type_components(a.type) != n_components)
      fail(where + ": has " + std::to_string(type_components(a.type)) + " components, expected " +
           std::to_string(n_components));
    const size_t elem = size_t(comp_bytes) * size_t(n_components);
    // Every size is checked against the bytes that back it before anything is allocated: a
    // 300-byte file may declare a count of 2^31.
    const unsigned char* p = nullptr;
    size_t stride = elem;
    const auto unpacked = decoded ? decoded->find(index) : DecodedAccessors::const_iterator();
    if (decoded && unpacked != decoded->end()) {
      LR_CHECK(unpacked->second.size() == a.count * elem);  // decode_draco_primitive wrote count elements
      p = unpacked->second.data();
    } else if (a.bufferView >= 0) {
      if (size_t(a.bufferView) >= m_model.bufferViews.size())
        fail(where + ": bufferView " + std::to_string(a.bufferView) + " does not exist");
      const tinygltf::BufferView& v = m_model.bufferViews[size_t(a.bufferView)];
      stride = v.byteStride ? v.byteStride : elem;
      if (stride < elem) fail(where + ": byteStride " + std::to_string(stride) + " is smaller than an element");
      p = view_bytes(a.bufferView, a.byteOffset, a.count, elem, stride, where);
    } else if (a.count > kMaxUnbackedCount) {
      // No bufferView: zeros (plus sparse values), backed by nothing in the file.
      fail(where + ": count " + std::to_string(a.count) + " without a bufferView is too large (at most " +
           std::to_string(kMaxUnbackedCount) + ")");
    }
    std::vector<double> out(a.count * size_t(n_components), 0.0);
    if (p != nullptr) {
      for (size_t i = 0; i < a.count; ++i)
        for (int c = 0; c < n_components; ++c)
          out[i * size_t(n_components) + size_t(c)] =
              read_component(p + i * stride + size_t(c) * size_t(comp_bytes), a.componentType, a.normalized);
    }
    if (a.sparse.isSparse) {
      const auto& s = a.sparse;
      const size_t n = size_t(std::max(s.count, 0));
      const int idx_bytes = component_bytes(s.indices.componentType);
      if (idx_bytes == 0 || s.indices.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT)
        fail(where + ": sparse indices have invalid componentType " + std::to_string(s.indices.componentType));
      const unsigned char* ip =
          view_bytes(s.indices.bufferView, size_t(s.indices.byteOffset), n, size_t(idx_bytes), size_t(idx_bytes),
                     where + " sparse indices");
      const unsigned char* vp =
          view_bytes(s.values.bufferView, size_t(s.values.byteOffset), n, elem, elem, where + " sparse values");
      for (size_t k = 0; k < n; ++k) {
        const double target = read_component(ip + k * size_t(idx_bytes), s.indices.componentType, false);
        if (target < 0 || target >= double(a.count))
          fail(where + ": sparse index " + std::to_string(k) + " = " + std::to_string(uint64_t(target)) +
               " is out of range (count " + std::to_string(a.count) + ")");
        for (int c = 0; c < n_components; ++c)
          out[size_t(target) * size_t(n_components) + size_t(c)] =
              read_component(vp + k * elem + size_t(c) * size_t(comp_bytes), a.componentType, a.normalized);
      }
    }
    return out;
  }

  // ---- textures and materials ----

  // The decoded image, or nullopt for an external file tinygltf could not open.
  std::optional<LoadedImage> image_for(int image_index, std::string* missing_file) {
    if (auto it = m_images.encoded.find(image_index); it != m_images.encoded.end()) {
      LoadedImage decoded = read_image_from_memory(m_images.names[image_index], it->second.data(), it->second.size());
      m_images.encoded.erase(it);  // its pixels live on in the texture
      return decoded;
    }
    const tinygltf::Image& img = m_model.images[size_t(image_index)];
    if (img.bufferView >= 0) {
      const std::string what = label("image", image_index, img.name);
      const tinygltf::BufferView& v = m_model.bufferViews[size_t(img.bufferView)];  // index checked by tinygltf
      const unsigned char* p = view_bytes(img.bufferView, 0, 1, v.byteLength, v.byteLength, what);
      return read_image_from_memory(m_scene.path + " (" + what + ")", p, v.byteLength);
    }
    // An external file tinygltf could not open: it keeps the uri and decodes nothing.
    *missing_file = image_file(m_images, img.uri);
    return std::nullopt;
  }

  // image_for, with an image that does not decode completely (truncated, corrupt) a warning
  // and nullopt under allow_missing_textures, else the InputError naming it.
  std::optional<LoadedImage> decoded_image_for(int image_index, std::string* missing_file, const std::string& use) {
    try {
      return image_for(image_index, missing_file);
    } catch (const InputError& e) {
      if (!m_options.allow_missing_textures) throw;
      warn(use + ": " + e.what() + " (using grey)");
      return std::nullopt;
    }
  }

  int texture_for(int gltf_texture, bool srgb, const std::string& use) {
    if (gltf_texture < 0 || size_t(gltf_texture) >= m_model.textures.size())
      fail(use + ": texture " + std::to_string(gltf_texture) + " does not exist");
    const auto key = std::make_pair(gltf_texture, srgb);
    if (auto it = m_texture_map.find(key); it != m_texture_map.end()) return it->second;
    const tinygltf::Texture& t = m_model.textures[size_t(gltf_texture)];
    int result = -1;
    if (t.source < 0 && t.extensions.count("KHR_texture_basisu")) {
      ++m_basisu_only;  // one warning for all of them (load)
    } else if (t.source < 0) {
      warn(use + ": texture " + std::to_string(gltf_texture) + " has no source image lensrender can read; ignored");
    } else {
      if (size_t(t.source) >= m_model.images.size())
        fail(use + ": texture " + std::to_string(gltf_texture) + " names image " + std::to_string(t.source) +
             ", which does not exist");
      std::string missing;
      Texture tex;
      if (auto done = m_image_texture.find(t.source); done != m_image_texture.end()) {
        // The image already became a texture (its pixels were moved there): a copy, with
        // this use's colour decoding.
        const Texture& first = m_scene.textures[size_t(done->second)];
        tex = first;
        tex.srgb = srgb && (!first.texels8.empty() || !first.texels16.empty());
      } else if (std::optional<LoadedImage> image = decoded_image_for(t.source, &missing, use)) {
        const tinygltf::Image& gi = m_model.images[size_t(t.source)];
        tex = make_texture(std::move(*image), gi.uri.empty() ? "<embedded>" : image_file(m_images, gi.uri), srgb);
        m_image_texture[t.source] = int(m_scene.textures.size());
      } else if (missing.empty()) {
        tex = make_grey_texture("<undecodable>");  // warned by decoded_image_for
      } else if (m_options.allow_missing_textures) {
        warn(use + ": texture file not found: " + missing + " (using grey)");
        tex = make_grey_texture(missing);
      } else {
        fail(use + ": texture file not found: " + missing);
      }
      if (t.sampler >= 0) {
        if (size_t(t.sampler) >= m_model.samplers.size())
          fail(use + ": sampler " + std::to_string(t.sampler) + " does not exist");
        const tinygltf::Sampler& s = m_model.samplers[size_t(t.sampler)];
        tex.wrap_s = wrap_mode(s.wrapS);
        tex.wrap_t = wrap_mode(s.wrapT);
        tex.nearest = s.magFilter == TINYGLTF_TEXTURE_FILTER_NEAREST;
      }
      m_scene.textures.push_back(std::move(tex));
      result = int(m_scene.textures.size() - 1);
    }
    m_texture_map[key] = result;
    return result;
  }

  TextureRef texture_ref(const tinygltf::TextureInfo& info, bool srgb, const std::string& use) {
    TextureRef ref;
    if (info.index < 0) return ref;
    ref.texture = texture_for(info.index, srgb, use);
    ref.texcoord = info.texCoord;
    // KHR_texture_transform: M = T(offset) * R(rotation) * S(scale), with the extension's
    // rotation matrix [cos sin; -sin cos] (rotation counter-clockwise in uv with v down).
    if (auto it = info.extensions.find("KHR_texture_transform"); it != info.extensions.end()) {
      const tinygltf::Value& x = it->second;
      double ox = 0, oy = 0, sx = 1, sy = 1;
      if (x.Has("offset") && x.Get("offset").IsArray() && x.Get("offset").ArrayLen() == 2) {
        ox = x.Get("offset").Get(0).GetNumberAsDouble();
        oy = x.Get("offset").Get(1).GetNumberAsDouble();
      }
      if (x.Has("scale") && x.Get("scale").IsArray() && x.Get("scale").ArrayLen() == 2) {
        sx = x.Get("scale").Get(0).GetNumberAsDouble();
        sy = x.Get("scale").Get(1).GetNumberAsDouble();
      }
      const double r = number_or(x, "rotation", 0);
      if (!all_finite({ox, oy, sx, sy, r})) fail(use + ": KHR_texture_transform has a non-finite value");
      const double c = std::cos(r), s = std::sin(r);
      const double m[6] = {sx * c, sy * s, ox, -sx * s, sy * c, oy};
      for (int i = 0; i < 6; ++i) ref.uv_transform[i] = float(m[i]);
      if (x.Has("texCoord")) ref.texcoord = int(number_or(x, "texCoord", ref.texcoord));
    }
    if (ref.texcoord < 0 || ref.texcoord > 1) {
      warn(use + ": TEXCOORD_" + std::to_string(ref.texcoord) + " is not supported; using TEXCOORD_0");
      ref.texcoord = 0;
    }
    return ref;
  }

  // A textureInfo object inside an extension (tinygltf parses only the core ones).
  TextureRef extension_texture(const tinygltf::Value& ext, const char* key, bool srgb, const std::string& use) {
    if (!ext.Has(key)) return {};
    const tinygltf::Value& v = ext.Get(key);
    if (!v.IsObject() || !v.Has("index") || !v.Get("index").IsNumber()) fail(use + ": " + key + " needs an index");
    tinygltf::TextureInfo info;
    info.index = int(number_or(v, "index", -1));
    info.texCoord = int(number_or(v, "texCoord", 0));
    if (v.Has("extensions") && v.Get("extensions").IsObject()) {
      const tinygltf::Value& e = v.Get("extensions");
      for (const std::string& k : e.Keys()) info.extensions[k] = e.Get(k);
    }
    return texture_ref(info, srgb, use + " " + key);
  }

  double extension_number(const tinygltf::Value& ext, const char* key, double fallback, const std::string& what) {
    const double v = number_or(ext, key, fallback);
    if (!std::isfinite(v)) fail(what + ": " + key + " is not finite");
    return v;
  }

  // KHR_materials_transmission, _ior, _volume and _specular (factors; the specular colour
  // and textures are not modelled and are reported once per material).
  void convert_material_extensions(const tinygltf::Material& g, Material& m, const std::string& what) {
    if (auto it = g.extensions.find("KHR_materials_transmission"); it != g.extensions.end()) {
      const std::string w = what + " KHR_materials_transmission";
      m.transmission = float(std::clamp(extension_number(it->second, "transmissionFactor", 0, w), 0.0, 1.0));
      m.transmission_texture = extension_texture(it->second, "transmissionTexture", false, w);
    }
    if (auto it = g.extensions.find("KHR_materials_ior"); it != g.extensions.end()) {
      const double ior = extension_number(it->second, "ior", 1.5, what + " KHR_materials_ior");
      // 0 stands for an infinite index (the spec's conversion of specular-glossiness
      // materials): an F0 of 1, which KHR_materials_specular's colour then scales.
      if (ior < 1 && ior != 0) fail(what + " KHR_materials_ior: ior " + std::to_string(ior) + " is below 1 (and not 0)");
      if (ior == 0 && m.transmission > 0)
        fail(what + " KHR_materials_ior: ior 0 (infinite) on a transmitting material refracts nothing");
      m.ior = float(std::min(ior, 1e6));
    }
    if (auto it = g.extensions.find("KHR_materials_volume"); it != g.extensions.end()) {
      const std::string w = what + " KHR_materials_volume";
      const tinygltf::Value& v = it->second;
      const double thickness = extension_number(v, "thicknessFactor", 0, w);
      const double distance = number_or(v, "attenuationDistance", 3.0e38);
      if (thickness < 0 || !(distance > 0)) fail(w + ": thicknessFactor must be >= 0 and attenuationDistance > 0");
      // The spec: thickness 0 means thin-walled; any thickness makes the mesh a volume, whose
      // real path lengths the path tracer measures (thicknessFactor itself only serves
      // rasterisers that cannot).
      m.thin_walled = !(thickness > 0);
      m.attenuation_distance_m = float(std::min(distance * m_options.scene_scale_m, 3.0e38));
      if (v.Has("attenuationColor")) {
        const tinygltf::Value& c = v.Get("attenuationColor");
        if (!c.IsArray() || c.ArrayLen() != 3) fail(w + ": attenuationColor needs 3 numbers");
        for (int k = 0; k < 3; ++k) {
          const double x = c.Get(k).GetNumberAsDouble();
          if (!(x >= 0 && x <= 1)) fail(w + ": attenuationColor components must lie in [0, 1]");
          m.attenuation_color[k] = float(x);
        }
      }
    }
    if (auto it = g.extensions.find("KHR_materials_specular"); it != g.extensions.end()) {
      // F0 = min(f0(ior) specularColor, 1) and F90 = specularFactor (the extension's
      // "Interaction with other extensions"): ior 1000 (or 0) with colour 0 has no F0 at all.
      const std::string w = what + " KHR_materials_specular";
      const tinygltf::Value& v = it->second;
      m.specular = float(std::clamp(extension_number(v, "specularFactor", 1, w), 0.0, 1.0));
      m.specular_texture = extension_texture(v, "specularTexture", false, w);
      m.specular_color_texture = extension_texture(v, "specularColorTexture", true, w);
      if (v.Has("specularColorFactor")) {
        const tinygltf::Value& c = v.Get("specularColorFactor");
        if (!c.IsArray() || c.ArrayLen() != 3) fail(w + ": specularColorFactor needs 3 numbers");
        for (int k = 0; k < 3; ++k) {
          const double x = c.Get(k).GetNumberAsDouble();
          if (!(x >= 0 && x <= kMaxColourFactor)) fail(w + ": specularColorFactor components must be >= 0");
          m.specular_color[k] = float(x);
        }
      }
    }
    // Layers lensrender does not model: one warning per extension, naming its materials.
    for (const char* ext : {"KHR_materials_clearcoat", "KHR_materials_sheen", "KHR_materials_iridescence",
                            "KHR_materials_anisotropy", "KHR_materials_diffuse_transmission"})
      // (Those in extensionsUsed are named in check_extensions' warning already.)
      if (g.extensions.count(ext) && std::find(m_model.extensionsUsed.begin(), m_model.extensionsUsed.end(), ext) ==
                                         m_model.extensionsUsed.end())
        m_unmodelled[ext].push_back(what);
  }

  // KHR_materials_unlit: the base colour is what the eye sees, whatever the light. A path
  // tracer sees it only as radiance, so the surface emits its base colour (factor times
  // texture, as glTF's unlit shading gives) and scatters nothing: a sky dome or box is
  // seen as painted and lights the scene as an emitter of that radiance would.
  void make_unlit(Material& m) {
    m.emissive = m.base_color;
    m.emissive_texture = m.base_color_texture;
    m.base_color = {0, 0, 0};
    m.base_color_texture = {};
    if (m.alpha_mode != AlphaMode::Opaque) m.base_color_texture = m.emissive_texture;  // its alpha still masks
    m.metallic = 0;
    m.specular = 0;
    m.transmission = 0;
    m.emits_both_sides = m.double_sided;
  }

  void warn_unmodelled() {
    for (const auto& [ext, materials] : m_unmodelled) {
      std::string names;
      for (size_t i = 0; i < std::min<size_t>(3, materials.size()); ++i) names += (i ? ", " : "") + materials[i];
      if (materials.size() > 3) names += " and " + std::to_string(materials.size() - 3) + " more";
      warn(std::string(ext) + " is not modelled (the layer is left out) on " + names);
    }
  }

  Material convert_material(int index) {
    const tinygltf::Material& g = m_model.materials[size_t(index)];
    const std::string what = material_label(index);
    const auto& pbr = g.pbrMetallicRoughness;
    Material m;
    m.name = g.name;
    const std::vector<double> bc = pbr.baseColorFactor.size() == 4 ? pbr.baseColorFactor : std::vector<double>{1, 1, 1, 1};
    const std::vector<double> em = g.emissiveFactor.size() == 3 ? g.emissiveFactor : std::vector<double>{0, 0, 0};
    double strength = 1;
    if (auto it = g.extensions.find("KHR_materials_emissive_strength"); it != g.extensions.end())
      strength = number_or(it->second, "emissiveStrength", 1);
    if (!all_finite(bc) || !all_finite(em) || !all_finite({pbr.metallicFactor, pbr.roughnessFactor, strength, g.alphaCutoff}))
      fail(what + ": a factor is not finite");
    if (strength < 0) fail(what + ": emissiveStrength is negative");
    // The renderer holds colours as float: a factor beyond float's range (1e39) would be
    // infinite radiance, whose samples are dropped silently.
    for (const double v : {bc[0], bc[1], bc[2], bc[3], em[0] * strength, em[1] * strength, em[2] * strength})
      if (!(std::fabs(v) <= kMaxColourFactor)) {
        char value[32];
        std::snprintf(value, sizeof value, "%g", v);
        fail(what + ": a colour factor (" + value + ") is out of range (at most 1e30)");
      }
    if (std::min({em[0], em[1], em[2]}) < 0) fail(what + ": emissiveFactor is negative");
    m.base_color = {float(bc[0]), float(bc[1]), float(bc[2])};
    m.base_alpha = float(bc[3]);
    m.metallic = float(std::clamp(pbr.metallicFactor, 0.0, 1.0));
    m.roughness = float(std::clamp(pbr.roughnessFactor, 0.0, 1.0));
    m.emissive = Rgb{float(em[0]), float(em[1]), float(em[2])} * float(strength);
    m.base_color_texture = texture_ref(pbr.baseColorTexture, true, what + " baseColorTexture");
    m.metallic_roughness_texture = texture_ref(pbr.metallicRoughnessTexture, false, what + " metallicRoughnessTexture");
    m.emissive_texture = texture_ref(g.emissiveTexture, true, what + " emissiveTexture");
    if (g.alphaMode == "OPAQUE") m.alpha_mode = AlphaMode::Opaque;
    else if (g.alphaMode == "MASK") m.alpha_mode = AlphaMode::Mask;
    else if (g.alphaMode == "BLEND") m.alpha_mode = AlphaMode::Blend;
    else fail(what + ": alphaMode '" + g.alphaMode + "' is not OPAQUE, MASK or BLEND");
    m.alpha_cutoff = float(g.alphaCutoff);
    m.double_sided = g.doubleSided;
    convert_material_extensions(g, m, what);
    if (g.extensions.count("KHR_materials_unlit")) make_unlit(m);
    return m;
  }

  // ---- meshes ----

  std::optional<Mesh> convert_primitive(int mesh_index, int prim_index) {
    const tinygltf::Mesh& gm = m_model.meshes[size_t(mesh_index)];
    const tinygltf::Primitive& p = gm.primitives[size_t(prim_index)];
    const std::string what = mesh_label(mesh_index) + " primitive " + std::to_string(prim_index);
    const int mode = p.mode < 0 ? TINYGLTF_MODE_TRIANGLES : p.mode;
    if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP && mode != TINYGLTF_MODE_TRIANGLE_FAN) {
      warn(what + ": mode " + mode_name(mode) + " is not triangles; skipped");
      return std::nullopt;
    }
    const auto pos_it = p.attributes.find("POSITION");
    if (pos_it == p.attributes.end()) {
      warn(what + ": no POSITION attribute; skipped");
      return std::nullopt;
    }
    // KHR_draco_mesh_compression: the attributes it names and the indices come from the
    // decoded stream (Draco's faces are a triangle list), the others from their bufferViews.
    DecodedAccessors draco;
    if (p.extensions.count("KHR_draco_mesh_compression")) {
      if (mode != TINYGLTF_MODE_TRIANGLES)
        fail(what + ": KHR_draco_mesh_compression decodes triangles, but the primitive's mode is " +
             std::to_string(mode));
      draco = decode_draco_primitive(m_model, p, m_scene.path, what);
    }
    const std::vector<double> pos = read_accessor(pos_it->second, 3, what + " POSITION", &draco);
    const size_t n_vertices = pos.size() / 3;
    for (size_t i = 0; i < pos.size(); ++i)
      if (!std::isfinite(pos[i]) || std::fabs(pos[i]) > 1e30)
        fail(what + " POSITION (accessor " + std::to_string(pos_it->second) + "): vertex " + std::to_string(i / 3) +
             " is not finite");

    std::vector<double> normals, uvs[2];
    if (auto it = p.attributes.find("NORMAL"); it != p.attributes.end())
      normals = read_accessor(it->second, 3, what + " NORMAL", &draco);
    for (int s = 0; s < 2; ++s)
      if (auto it = p.attributes.find("TEXCOORD_" + std::to_string(s)); it != p.attributes.end())
        uvs[s] = read_accessor(it->second, 2, what + " TEXCOORD_" + std::to_string(s), &draco);
    // COLOR_0: RGB or RGBA, float or normalised unsigned byte/short (glTF 2.0, 3.7.2.1).
    std::vector<double> colors;
    int color_components = 0;
    if (auto it = p.attributes.find("COLOR_0"); it != p.attributes.end()) {
      const std::string cw = what + " COLOR_0";
      if (it->second < 0 || size_t(it->second) >= m_model.accessors.size())
        fail(cw + ": accessor " + std::to_string(it->second) + " does not exist");
      const tinygltf::Accessor& ca = m_model.accessors[size_t(it->second)];
      color_components = type_components(ca.type);
      if (color_components != 3 && color_components != 4) fail(cw + ": must be VEC3 or VEC4");
      const bool integer = ca.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE ||
                           ca.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
      if (!(ca.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT || (integer && ca.normalized)))
        fail(cw + ": must be float or normalized unsigned byte/short");
      colors = read_accessor(it->second, color_components, cw, &draco);
      if (colors.size() / size_t(color_components) != n_vertices)
        fail(what + ": COLOR_0 has " + std::to_string(colors.size() / size_t(color_components)) + " elements, POSITION " +
             std::to_string(n_vertices));
      for (double c : colors)
        if (!std::isfinite(c)) fail(cw + ": a colour is not finite");
    }
    if (!normals.empty() && normals.size() != pos.size())
      fail(what + ": NORMAL has " + std::to_string(normals.size() / 3) + " elements, POSITION " + std::to_string(n_vertices));
    for (int s = 0; s < 2; ++s)
      if (!uvs[s].empty() && uvs[s].size() / 2 != n_vertices)
        fail(what + ": TEXCOORD_" + std::to_string(s) + " has " + std::to_string(uvs[s].size() / 2) +
             " elements, POSITION " + std::to_string(n_vertices));

    // Vertex indices of the primitive's list (strip or fan as given), validated.
    std::vector<uint32_t> list;
    if (p.indices >= 0) {
      const std::vector<double> raw = read_accessor(p.indices, 1, what + " indices", &draco);
      const tinygltf::Accessor& ia = m_model.accessors[size_t(p.indices)];
      if (ia.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
          ia.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
          ia.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
        fail(what + " indices (accessor " + std::to_string(p.indices) + "): componentType " +
             std::to_string(ia.componentType) + " is not an unsigned integer type");
      list.resize(raw.size());
      for (size_t i = 0; i < raw.size(); ++i) {
        if (raw[i] >= double(n_vertices))
          fail(what + " indices (accessor " + std::to_string(p.indices) + "): index " + std::to_string(i) + " = " +
               std::to_string(uint64_t(raw[i])) + " is out of range (" + std::to_string(n_vertices) + " vertices)");
        list[i] = uint32_t(raw[i]);
      }
    } else {
      list.resize(n_vertices);
      for (size_t i = 0; i < n_vertices; ++i) list[i] = uint32_t(i);
    }

    // glTF 2.0 §3.7.2.1: strip triangle i = (i, i+1+i%2, i+2-i%2), fan i = (i+1, i+2, 0).
    std::vector<uint32_t> tris;
    if (mode == TINYGLTF_MODE_TRIANGLES) {
      if (list.size() % 3 != 0) warn(what + ": index count is not a multiple of 3; the last partial triangle is ignored");
      tris.assign(list.begin(), list.begin() + ptrdiff_t(list.size() / 3 * 3));
    } else if (list.size() >= 3) {
      for (size_t i = 0; i + 2 < list.size(); ++i) {
        if (mode == TINYGLTF_MODE_TRIANGLE_STRIP)
          tris.insert(tris.end(), {list[i], list[i + 1 + i % 2], list[i + 2 - i % 2]});
        else
          tris.insert(tris.end(), {list[i + 1], list[i + 2], list[0]});
      }
    }

    // Keep only referenced vertices: exporters often share one big vertex array between
    // primitives, which would otherwise be copied once per primitive.
    Mesh mesh;
    mesh.name = gm.name.empty() ? "mesh " + std::to_string(mesh_index) : gm.name;
    if (gm.primitives.size() > 1) mesh.name += "#" + std::to_string(prim_index);
    std::vector<uint32_t> remap(n_vertices, UINT32_MAX);
    mesh.indices.reserve(tris.size());
    for (uint32_t v : tris) {
      if (remap[v] == UINT32_MAX) {
        remap[v] = uint32_t(mesh.positions.size());
        mesh.positions.push_back({float(pos[3 * v]), float(pos[3 * v + 1]), float(pos[3 * v + 2])});
        if (!normals.empty()) {
          Vec3f n{float(normals[3 * v]), float(normals[3 * v + 1]), float(normals[3 * v + 2])};
          const float len = length(n);
          mesh.normals.push_back(len > 0 && std::isfinite(len) ? n / len : Vec3f{0, 0, 0});
        }
        for (int s = 0; s < 2; ++s)
          if (!uvs[s].empty()) mesh.texcoords[s].push_back({float(uvs[s][2 * v]), float(uvs[s][2 * v + 1])});
        if (!colors.empty()) {
          const double* c = &colors[size_t(color_components) * v];
          mesh.colors.push_back({float(c[0]), float(c[1]), float(c[2])});
          mesh.color_alphas.push_back(color_components == 4 ? float(c[3]) : 1.0f);
        }
      }
      mesh.indices.push_back(remap[v]);
    }
    if (p.material >= 0) {
      if (size_t(p.material) >= m_scene.materials.size())
        fail(what + ": material " + std::to_string(p.material) + " does not exist");
      mesh.material = p.material;
    }
    if (std::all_of(mesh.color_alphas.begin(), mesh.color_alphas.end(), [](float a) { return a == 1.0f; }))
      mesh.color_alphas.clear();
    m_scene.stats.degenerate_triangles_skipped += remove_degenerate_triangles(mesh);
    return mesh;
  }

  const std::vector<int>& meshes_for(int gltf_mesh) {
    if (!m_mesh_done[size_t(gltf_mesh)]) {
      m_mesh_done[size_t(gltf_mesh)] = true;
      const auto& prims = m_model.meshes[size_t(gltf_mesh)].primitives;
      for (size_t p = 0; p < prims.size(); ++p)
        if (auto mesh = convert_primitive(gltf_mesh, int(p))) {
          m_scene.meshes.push_back(std::move(*mesh));
          m_mesh_map[size_t(gltf_mesh)].push_back(int(m_scene.meshes.size() - 1));
        }
    }
    return m_mesh_map[size_t(gltf_mesh)];
  }

  // ---- nodes ----

  Mat4 local_transform(int i) const {
    const tinygltf::Node& n = m_model.nodes[size_t(i)];
    const std::string what = node_label(i);
    Mat4 m;
    if (!n.matrix.empty()) {
      if (n.matrix.size() != 16) fail(what + ": matrix has " + std::to_string(n.matrix.size()) + " numbers, expected 16");
      m = Mat4::from_column_major(n.matrix.data());
    } else {
      Mat4 t, r, s;
      if (!n.translation.empty()) {
        if (n.translation.size() != 3) fail(what + ": translation needs 3 numbers");
        t = Mat4::translate({n.translation[0], n.translation[1], n.translation[2]});
      }
      if (!n.rotation.empty()) {
        if (n.rotation.size() != 4) fail(what + ": rotation needs 4 numbers (a quaternion)");
        const auto& q = n.rotation;
        if (!all_finite(q) || q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3] == 0)
          fail(what + ": rotation is not a valid quaternion");
        r = Mat4::rotate_quaternion(q[0], q[1], q[2], q[3]);
      }
      if (!n.scale.empty()) {
        if (n.scale.size() != 3) fail(what + ": scale needs 3 numbers");
        s = Mat4::scale({n.scale[0], n.scale[1], n.scale[2]});
      }
      m = t * r * s;
    }
    if (!m.is_finite()) fail(what + ": transform is not finite");
    return m;
  }

  // Every node must have at most one parent and no node may be its own ancestor.
  void check_node_graph() const {
    const size_t n = m_model.nodes.size();
    std::vector<int> parent(n, -1);
    for (size_t i = 0; i < n; ++i)
      for (int c : m_model.nodes[i].children) {
        if (c < 0 || size_t(c) >= n) fail(node_label(int(i)) + ": child " + std::to_string(c) + " does not exist");
        if (size_t(c) == i) fail(node_label(int(i)) + ": is its own child (cycle in the node hierarchy)");
        if (parent[size_t(c)] >= 0 && parent[size_t(c)] != int(i))
          fail(node_label(c) + ": has two parents (" + node_label(parent[size_t(c)]) + " and " + node_label(int(i)) + ")");
        parent[size_t(c)] = int(i);
      }
    // With one parent each, a cycle shows as a parent chain that returns to where it began.
    std::vector<int> state(n, 0);  // 0 unvisited, 1 on the current chain, 2 known to reach a root
    for (size_t start = 0; start < n; ++start) {
      std::vector<int> chain;
      int i = int(start);
      while (i >= 0 && state[size_t(i)] == 0) {
        state[size_t(i)] = 1;
        chain.push_back(i);
        i = parent[size_t(i)];
      }
      if (i >= 0 && state[size_t(i)] == 1) fail(node_label(i) + ": is its own ancestor (cycle in the node hierarchy)");
      for (int c : chain) state[size_t(c)] = 2;
    }
  }

  void load_nodes() {
    check_node_graph();
    for (const tinygltf::Node& node : m_model.nodes) m_scene.object_names.push_back(node.name);
    std::vector<int> roots;
    const int scene_index = m_model.defaultScene >= 0 ? m_model.defaultScene : (m_model.scenes.empty() ? -1 : 0);
    if (scene_index >= 0) {
      if (size_t(scene_index) >= m_model.scenes.size()) fail("scene " + std::to_string(scene_index) + " does not exist");
      roots = m_model.scenes[size_t(scene_index)].nodes;
      for (int r : roots)
        if (r < 0 || size_t(r) >= m_model.nodes.size())
          fail("scene " + std::to_string(scene_index) + ": node " + std::to_string(r) + " does not exist");
    } else {
      // No scene: every node without a parent is a root.
      std::vector<bool> is_child(m_model.nodes.size(), false);
      for (const auto& n : m_model.nodes)
        for (int c : n.children) is_child[size_t(c)] = true;
      for (size_t i = 0; i < is_child.size(); ++i)
        if (!is_child[i]) roots.push_back(int(i));
    }
    // --scene-scale: glTF is in metres, but a model written in millimetres (or one that fits
    // in a hand) is brought to a size and distance the lens can focus on.
    const double scale = m_options.scene_scale_m;
    const Mat4 root = Mat4::scale({scale, scale, scale});
    std::vector<std::pair<int, Mat4>> stack;
    for (auto it = roots.rbegin(); it != roots.rend(); ++it) stack.push_back({*it, root});
    std::vector<bool> visited(m_model.nodes.size(), false);
    while (!stack.empty()) {
      auto [i, parent_world] = stack.back();
      stack.pop_back();
      if (visited[size_t(i)]) fail(node_label(i) + ": is listed more than once in the scene");
      visited[size_t(i)] = true;
      const Mat4 world = parent_world * local_transform(i);
      // Finite factors can still multiply to infinity down a deep hierarchy.
      if (!world.is_finite()) fail(node_label(i) + ": world transform is not finite (the scales along its parents overflow)");
      visit_node(i, world);
      const auto& children = m_model.nodes[size_t(i)].children;
      for (auto c = children.rbegin(); c != children.rend(); ++c) stack.push_back({*c, world});
    }
  }

  void visit_node(int i, const Mat4& world) {
    const tinygltf::Node& n = m_model.nodes[size_t(i)];
    const std::string what = node_label(i);
    if (n.mesh >= 0) {
      if (size_t(n.mesh) >= m_model.meshes.size()) fail(what + ": mesh " + std::to_string(n.mesh) + " does not exist");
      if (std::fabs(world.determinant3x3()) < 1e-30) {
        warn(what + ": transform is singular (zero scale); its mesh is skipped");
      } else {
        for (int mesh : meshes_for(n.mesh)) {
          m_scene.instances.push_back({mesh, world, i});
          m_scene.stats.triangles += m_scene.meshes[size_t(mesh)].indices.size() / 3;
        }
      }
    }
    if (n.camera >= 0) {
      if (size_t(n.camera) >= m_model.cameras.size()) fail(what + ": camera " + std::to_string(n.camera) + " does not exist");
      add_camera(i, world);
    }
    if (auto it = n.extensions.find("KHR_lights_punctual"); it != n.extensions.end()) {
      const int light = int(number_or(it->second, "light", -1));
      if (light < 0 || size_t(light) >= m_model.lights.size())
        fail(what + ": KHR_lights_punctual light " + std::to_string(light) + " does not exist");
      add_light(light, world, what);
    }
  }

  void add_camera(int node, const Mat4& world) {
    const tinygltf::Node& n = m_model.nodes[size_t(node)];
    const tinygltf::Camera& c = m_model.cameras[size_t(n.camera)];
    // Remove scale and shear, keeping the view direction (-Z) and up (+Y): z, then y made
    // orthogonal to it, then x = y x z (right-handed).
    Vec3d z{world.m[0][2], world.m[1][2], world.m[2][2]};
    Vec3d y{world.m[0][1], world.m[1][1], world.m[2][1]};
    if (length(z) == 0 || length(cross(z, y)) == 0) fail(node_label(node) + ": camera transform is singular");
    z = normalize(z);
    y = normalize(y - z * dot(y, z));
    const Vec3d x = cross(y, z);
    CameraPlacement cam;
    cam.name = !n.name.empty() ? n.name : (!c.name.empty() ? c.name : "camera " + std::to_string(n.camera));
    cam.camera_name = c.name;
    for (int r = 0; r < 3; ++r) {
      cam.world_from_camera.m[size_t(r)] = {x[r], y[r], z[r], world.m[size_t(r)][3]};
    }
    if (c.type == "perspective") {
      cam.yfov_rad = float(c.perspective.yfov);
      cam.aspect_ratio = float(c.perspective.aspectRatio);
    } else {
      warn(node_label(node) + ": camera is " + c.type + "; only its placement is used");
    }
    m_scene.cameras.push_back(cam);
  }

  void add_light(int index, const Mat4& world, const std::string& what) {
    const tinygltf::Light& g = m_model.lights[size_t(index)];
    PunctualLight l;
    l.name = g.name;
    if (g.type == "point") l.type = PunctualLight::Type::Point;
    else if (g.type == "spot") l.type = PunctualLight::Type::Spot;
    else if (g.type == "directional") l.type = PunctualLight::Type::Directional;
    else fail(what + ": light " + std::to_string(index) + " has unknown type " + quote_input(g.type));
    if (g.color.size() == 3) l.color = {float(g.color[0]), float(g.color[1]), float(g.color[2])};
    if (!all_finite(g.color) || !all_finite({g.intensity, g.range, g.spot.innerConeAngle, g.spot.outerConeAngle}) ||
        g.intensity < 0)
      fail(what + ": light " + std::to_string(index) + " has a non-finite or negative value");
    l.intensity = float(g.intensity);
    l.range = float(g.range);
    l.inner_cone_rad = float(g.spot.innerConeAngle);
    l.outer_cone_rad = float(g.spot.outerConeAngle);
    l.position = vec_cast<float>(world.apply_point({0, 0, 0}));
    const Vec3d d = world.apply_vector({0, 0, -1});
    if (length(d) == 0) fail(what + ": light transform is singular");
    l.direction = vec_cast<float>(normalize(d));
    m_scene.lights.push_back(l);
  }

  const tinygltf::Model& m_model;
  ImageContext& m_images;
  LoadOptions m_options;
  Scene m_scene;
  std::vector<std::vector<int>> m_mesh_map;  // glTF mesh -> lr meshes (one per triangle primitive)
  std::vector<bool> m_mesh_done;
  std::map<std::pair<int, bool>, int> m_texture_map;  // (glTF texture, sRGB) -> Scene::textures
  std::map<int, int> m_image_texture;  // glTF image -> the first Scene::textures entry made of it
  std::map<std::string, std::vector<std::string>> m_unmodelled;  // material extension -> materials
  int m_basisu_only = 0;  // texture uses whose only image is KTX2
};

// tinygltf turns extras and extensions into nested Values recursively, one stack frame per
// level: 20,000 nested arrays overflowed the stack (issue 25, as for JSON lenses). No glTF
// needs more than a few dozen levels, so the nesting is bounded before anything is parsed.
constexpr size_t kMaxJsonDepth = 256;

// Throws at the bracket of `json` (a .gltf, or a .glb's JSON chunk) that nests deeper than
// kMaxJsonDepth arrays and objects; brackets inside strings do not count. The place is a
// line and column in a .gltf, the file alone for a .glb.
void check_json_nesting(std::string_view json, const std::string& path, bool text_file) {
  size_t depth = 0;
  int line = 1;
  size_t line_start = 0;
  for (size_t i = 0; i < json.size(); ++i) {
    const char c = json[i];
    if (c == '\n') {
      ++line;
      line_start = i + 1;
    } else if (c == '"') {
      for (++i; i < json.size() && json[i] != '"'; ++i) i += json[i] == '\\';
    } else if ((c == '{' || c == '[') && ++depth > kMaxJsonDepth) {
      throw InputError(text_file ? FileLoc{path, line, int(i - line_start) + 1} : FileLoc{path},
                       "invalid glTF: nested deeper than " + std::to_string(kMaxJsonDepth) + " arrays and objects");
    } else if ((c == '}' || c == ']') && depth > 0) {
      --depth;
    }
  }
}

}  // namespace

Scene load_gltf(const std::string& path, const LoadOptions& options) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(FileLoc{path}, "file not found");
  if (!fs::is_regular_file(path, ec)) throw InputError(FileLoc{path}, "not a regular file");
  std::vector<unsigned char> bytes;
  std::string why;
  if (!read_regular_file(path, &bytes, &why)) throw InputError(FileLoc{path}, why);
  return load_gltf_from_memory(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()), path,
                               options);
}

Scene load_gltf_from_memory(std::string_view bytes, const std::string& path, const LoadOptions& options) {
  link_tinygltf_implementation();
  const bool binary = bytes.size() >= 4 && bytes.substr(0, 4) == "glTF";
  if (!binary) {
    check_json_nesting(bytes, path, true);
  } else if (bytes.size() >= 20) {
    // .glb: a 12-byte header, then the JSON chunk's length (little-endian) and type.
    uint32_t length = 0;
    for (int k = 3; k >= 0; --k) length = length << 8 | static_cast<unsigned char>(bytes[12 + size_t(k)]);
    check_json_nesting(bytes.substr(20, length), path, false);
  }

  ImageContext images;
  images.gltf_path = path;
  images.base_dir = fs::path(path).parent_path().string();
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&decode_image, &images);
  loader.SetFsCallbacks({&file_exists, &expand_file_path, &read_whole_file, &write_whole_file, &images});
  // Compressed files have parts tinygltf refuses (empty fallback buffers, Draco indices).
  TinygltfWorkarounds workarounds;
  const std::optional<std::string> loadable = prepare_for_tinygltf(bytes, &workarounds);
  if (loadable) bytes = *loadable;
  tinygltf::Model model;
  std::string err, warn;
  bool ok = false;
  try {
    ok = binary ? loader.LoadBinaryFromMemory(&model, &err, &warn, reinterpret_cast<const unsigned char*>(bytes.data()),
                                              unsigned(std::min<size_t>(bytes.size(), UINT32_MAX)), images.base_dir)
                : loader.LoadASCIIFromString(&model, &err, &warn, bytes.data(),
                                             unsigned(std::min<size_t>(bytes.size(), UINT32_MAX)), images.base_dir);
  } catch (const std::exception& e) {
    // tinygltf 2.7 indexes some vectors with at(): a .glb buffer of byteLength 0 throws.
    err = std::string("the parser failed (") + e.what() + ")";
  }
  if (!images.error.empty()) throw InputError(FileLoc{path}, "cannot decode texture: " + images.error);
  if (!ok) throw InputError(FileLoc{path}, "invalid glTF: " + (err.empty() ? std::string("unknown error") : trim_lines(err)));

  restore_after_tinygltf(model, workarounds);
  decode_meshopt_views(model, path);
  Scene scene = GltfLoader(model, images, path, options).load();
  for (const std::string& file : images.files_read) scene.note_file_read(file);
  // tinygltf's own warnings, except those about image files (reported above, by name).
  std::istringstream lines(warn);
  std::string line;
  while (std::getline(lines, line)) {
    if (line.empty() || line.find("image") != std::string::npos || line.find("File not found") != std::string::npos)
      continue;
    scene.warnings.push_back(path + ": " + line);
  }
  return scene;
}

}  // namespace lr
