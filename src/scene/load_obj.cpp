#include "scene/load_obj.h"

#include <tiny_obj_loader.h>

#include <algorithm>
#include <cmath>
#include <charconv>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string_view>
#include <unordered_map>

#include "core/error.h"

namespace lr {
namespace {

namespace fs = std::filesystem;

// MTL Ks/Ns (Phong exponent) -> metallic-roughness. Blinn-Phong with exponent Ns matches a
// Beckmann distribution of slope alpha = sqrt(2 / (Ns + 2)) (Walter et al. 2007, eq. 33);
// GGX is close to Beckmann at equal alpha, and glTF's roughness is sqrt(alpha) (alpha =
// roughness^2). Ks's colour has no place in metallic-roughness (dielectric F0 is 0.04), so
// it only decides whether the surface is glossy at all: Ks = 0 means pure Lambertian.
float roughness_from_phong(float ns) {
  const double alpha = std::sqrt(2.0 / (std::max(double(ns), 0.0) + 2.0));
  return float(std::sqrt(alpha));
}

// The largest OBJ or MTL file read.
constexpr uint64_t kMaxFileBytes = uint64_t(4) << 30;

// A whole regular file (a FIFO or device would block or never end); InputError otherwise.
std::string read_regular_file(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(FileLoc{path}, "file not found");
  if (!fs::is_regular_file(path, ec)) throw InputError(FileLoc{path}, "not a regular file");
  const uint64_t size = fs::file_size(path, ec);
  if (ec || size > kMaxFileBytes)
    throw InputError(FileLoc{path}, ec ? "cannot read the file: " + ec.message()
                                       : "the file is " + std::to_string(size) + " bytes; lensrender reads at most " +
                                             std::to_string(kMaxFileBytes));
  std::ifstream in(path, std::ios::binary);
  std::string text(size_t(size), '\0');
  if (size > 0) in.read(text.data(), std::streamsize(size));
  if (!in || size_t(in.gcount()) != size) throw InputError(FileLoc{path}, "cannot read the file");
  return text;
}

// `mtllib NAME` next to the OBJ file, regular files only (tinyobjloader's own reader opens
// whatever the name says, a FIFO included).
class MtlFileReader : public tinyobj::MaterialReader {
 public:
  MtlFileReader(fs::path dir, Scene* read_by) : m_dir(std::move(dir)), m_read_by(read_by) {}
  bool operator()(const std::string& name, std::vector<tinyobj::material_t>* materials,
                  std::map<std::string, int>* material_map, std::string* warn, std::string* err) override {
    std::string rel = name;
    std::replace(rel.begin(), rel.end(), '\\', '/');
    const std::string file = (m_dir / rel).lexically_normal().string();
    try {
      std::istringstream text(read_regular_file(file));
      m_read_by->note_file_read(file);
      tinyobj::LoadMtl(material_map, materials, &text, warn, err);
      return true;
    } catch (const InputError& e) {
      if (warn) *warn += "material library " + std::string(e.what()) + "\n";
      return false;
    }
  }

 private:
  fs::path m_dir;
  Scene* m_read_by;  // notes the libraries read
};

// MTL text given in memory answers every `mtllib`.
class MtlTextReader : public tinyobj::MaterialReader {
 public:
  explicit MtlTextReader(std::string_view text) : m_text(text) {}
  bool operator()(const std::string&, std::vector<tinyobj::material_t>* materials,
                  std::map<std::string, int>* material_map, std::string* warn, std::string* err) override {
    std::istringstream text(m_text);
    tinyobj::LoadMtl(material_map, materials, &text, warn, err);
    return true;
  }

 private:
  std::string m_text;
};

// What tinyobjloader does not say: it keeps no line numbers (an index error could only
// name the shape and face) and reads a coordinate "nan" without complaint. One pass over
// the text first checks every v / vt / vn number and every face index, naming the line;
// a normal index out of range is a warning (that corner falls back to the geometric
// normal, as tinyobjloader's own reader does).
class ObjTextCheck {
 public:
  ObjTextCheck(const std::string& path, std::vector<std::string>* warnings) : m_path(path), m_warnings(warnings) {}

  void run(std::string_view text) {
    int line = 0;
    for (size_t pos = 0; pos <= text.size();) {
      size_t end = text.find('\n', pos);
      if (end == std::string_view::npos) end = text.size();
      ++line;
      check_line(text.substr(pos, end - pos), line);
      pos = end + 1;
    }
    check_forward(m_max_v, m_nv, "vertex", "vertices");
    check_forward(m_max_vt, m_nvt, "texture coordinate", "texture coordinates");
    if (m_max_vn.value > m_nvn) warn_normal(m_max_vn, m_nvn);
  }

 private:
  struct IndexUse {
    long long value = 0;
    int line = 0, column = 0;
  };

  [[noreturn]] void fail(int line, int column, const std::string& what) const {
    throw InputError({m_path, line, column}, what);
  }

  static bool blank(char c) { return c == ' ' || c == '\t' || c == '\r'; }

  void check_line(std::string_view l, int line) {
    std::vector<std::pair<std::string_view, int>> words;  // (word, column)
    for (size_t i = 0; i < l.size();) {
      while (i < l.size() && blank(l[i])) ++i;
      if (i >= l.size() || l[i] == '#') break;
      size_t j = i;
      while (j < l.size() && !blank(l[j])) ++j;
      words.push_back({l.substr(i, j - i), int(i) + 1});
      i = j;
    }
    if (words.empty()) return;
    const std::string_view key = words[0].first;
    if (key == "v" || key == "vn" || key == "vt") {
      for (size_t k = 1; k < words.size(); ++k) {
        const std::string word(words[k].first);
        char* end = nullptr;
        const double v = std::strtod(word.c_str(), &end);
        if (end != word.c_str() + word.size())
          fail(line, words[k].second, "coordinate " + quote_input(word) + " is not a number");
        if (!std::isfinite(v) || std::fabs(v) > 1e30)
          fail(line, words[k].second, "coordinate " + quote_input(word) + " is not finite (or beyond 1e30)");
      }
      (key == "v" ? m_nv : key == "vn" ? m_nvn : m_nvt) += 1;
    } else if (key == "f") {
      for (size_t k = 1; k < words.size(); ++k) check_corner(words[k].first, line, words[k].second);
    }
  }

  // One face corner v, v/vt, v//vn or v/vt/vn; negative indices count back from the last
  // element read so far, positive ones may refer forward (checked at the end).
  void check_corner(std::string_view corner, int line, int column) {
    std::string_view part[3];
    size_t n = 0;
    for (size_t start = 0; n < 3;) {
      const size_t slash = corner.find('/', start);
      part[n++] = corner.substr(start, slash == std::string_view::npos ? std::string_view::npos : slash - start);
      if (slash == std::string_view::npos) break;
      start = slash + 1;
    }
    const long long counts[3] = {m_nv, m_nvt, m_nvn};
    const char* names[3] = {"vertex", "texture coordinate", "normal"};
    IndexUse* maxima[3] = {&m_max_v, &m_max_vt, &m_max_vn};
    for (size_t i = 0; i < n; ++i) {
      if (part[i].empty()) {
        if (i == 0) fail(line, column, "face corner " + quote_input(corner) + " has no vertex index");
        continue;
      }
      long long index = 0;
      const auto [ptr, ec] = std::from_chars(part[i].data(), part[i].data() + part[i].size(), index);
      if (ec != std::errc() || ptr != part[i].data() + part[i].size() || index == 0)
        fail(line, column, std::string(names[i]) + " index " + quote_input(part[i]) +
                               " is not a valid OBJ index (1, 2, ... or -1, -2, ...)");
      if (index < 0 && -index > counts[i]) {
        if (i == 2) {
          warn_normal({index, line, column}, counts[i]);
          continue;
        }
        fail(line, column, std::string(names[i]) + " index " + std::to_string(index) + " is out of range (" +
                               std::to_string(counts[i]) + " so far)");
      }
      if (index > maxima[i]->value) *maxima[i] = {index, line, column};
    }
  }

  void check_forward(const IndexUse& use, long long count, const char* name, const char* plural) const {
    if (use.value > count)
      fail(use.line, use.column, std::string(name) + " index " + std::to_string(use.value) + " is out of range (" +
                                     std::to_string(count) + " " + plural + ")");
  }

  void warn_normal(const IndexUse& use, long long count) {
    if (m_normal_warned) return;
    m_normal_warned = true;
    m_warnings->push_back(FileLoc{m_path, use.line, use.column}.to_string() + ": normal index " +
                          std::to_string(use.value) + " is out of range (" + std::to_string(count) +
                          " normals); such corners use the geometric normal");
  }

  const std::string& m_path;
  std::vector<std::string>* m_warnings;
  long long m_nv = 0, m_nvt = 0, m_nvn = 0;
  IndexUse m_max_v, m_max_vt, m_max_vn;
  bool m_normal_warned = false;
};

class ObjLoader {
 public:
  ObjLoader(const std::string& path, const ObjLoadOptions& options) : m_path(path), m_options(options) {
    m_scene.path = path;
    m_dir = fs::path(path).parent_path();
  }

  // `mtl`: where `mtllib` finds its materials.
  Scene load(std::string_view text, tinyobj::MaterialReader& mtl) {
    if (!(m_options.scene_scale_m > 0) || !std::isfinite(m_options.scene_scale_m))
      throw InputError::for_option("--scene-scale", "must be a positive number of metres per unit");
    ObjTextCheck(m_path, &m_scene.warnings).run(text);
    tinyobj::attrib_t attrib;
    std::vector<tinyobj::shape_t> shapes;
    std::vector<tinyobj::material_t> materials;
    std::string warnings, errors;
    std::istringstream stream{std::string(text)};
    if (!tinyobj::LoadObj(&attrib, &shapes, &materials, &warnings, &errors, &stream, &mtl, /*triangulate=*/true,
                          /*default_vcols_fallback=*/false))
      fail("invalid OBJ: " + trim(errors));
    forward_warnings(warnings);
    for (size_t i = 0; i < materials.size(); ++i) m_scene.materials.push_back(convert_material(materials[i]));
    warn_ignored();
    for (const tinyobj::shape_t& shape : shapes) add_shape(shape, attrib);

    const Mat4 world = Mat4::scale({m_options.scene_scale_m, m_options.scene_scale_m, m_options.scene_scale_m});
    for (size_t i = 0; i < m_scene.meshes.size(); ++i) {
      const Mesh& mesh = m_scene.meshes[i];
      m_scene.instances.push_back({int(i), world, m_mesh_object[i]});
      m_scene.stats.triangles += mesh.indices.size() / 3;
    }
    if (m_scene.stats.triangles == 0) warn("the scene has no triangles");
    collapse_repeated_warnings(m_scene.warnings);
    return std::move(m_scene);
  }

 private:
  [[noreturn]] void fail(const std::string& what) const { throw InputError(FileLoc{m_path}, what); }
  void warn(const std::string& what) { m_scene.warnings.push_back(m_path + ": " + what); }

  static std::string trim(const std::string& s) {
    std::string out;
    std::istringstream in(s);
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty()) continue;
      if (!out.empty()) out += "; ";
      out += line;
    }
    return out;
  }

  // tinyobjloader's warnings, as whole lines: it ends some with "\n." (the full stop opening
  // the next line).
  void forward_warnings(std::string w) {
    for (size_t at = 0; (at = w.find("\n.", at)) != std::string::npos;) w.replace(at, 2, ".\n");
    std::istringstream in(w);
    std::string line;
    while (std::getline(in, line))
      if (!line.empty()) warn(line);
  }

  int texture_for(const std::string& name, const tinyobj::texture_option_t& opt, bool srgb, const std::string& use,
                  TextureRef& ref) {
    // MTL files written on Windows use backslashes.
    std::string rel = name;
    std::replace(rel.begin(), rel.end(), '\\', '/');
    const std::string file = (m_dir / rel).lexically_normal().string();
    // OBJ texture options -s / -o: uv' = s uv + o in OBJ's v-up space; with v flipped
    // (v_ours = 1 - v_obj) that is u' = s_u u + o_u, v' = s_v v + (1 - s_v - o_v).
    const float su = float(opt.scale[0]), sv = float(opt.scale[1]);
    const float ou = float(opt.origin_offset[0]), ov = float(opt.origin_offset[1]);
    const float m[6] = {su, 0, ou, 0, sv, 1 - sv - ov};
    std::copy(m, m + 6, ref.uv_transform);
    const auto key = std::make_pair(file, srgb);
    if (auto it = m_textures.find(key); it != m_textures.end()) return it->second;
    Texture tex;
    std::error_code ec;
    if (!fs::is_regular_file(file, ec)) {
      if (!m_options.allow_missing_textures) fail(use + ": texture file not found: " + file);
      warn(use + ": texture file not found: " + file + " (using grey)");
      tex = make_grey_texture(file);
    } else {
      m_scene.note_file_read(file);
      try {
        tex = make_texture(read_image(file), file, srgb);
      } catch (const InputError& e) {
        // Truncated or corrupt: never rendered as the grey a decoder fills in silently.
        if (!m_options.allow_missing_textures) throw;
        warn(use + ": " + e.what() + " (using grey)");
        tex = make_grey_texture(file);
      }
    }
    tex.wrap_s = tex.wrap_t = opt.clamp ? WrapMode::ClampToEdge : WrapMode::Repeat;
    m_scene.textures.push_back(std::move(tex));
    return m_textures[key] = int(m_scene.textures.size() - 1);
  }

  // MTL as exporters write it, read as Blender's and 3ds Max's OBJ importers read it
  // (docs/scenes.md has the table): opacity comes from d (or Tr), never from the illum
  // number; a colour texture replaces its colour; every texture key is loaded or reported.
  Material convert_material(const tinyobj::material_t& t) {
    Material m;
    m.name = t.name;
    const std::string what = "material '" + t.name + "'";
    auto rgb = [](const tinyobj::real_t* c) { return Rgb{float(c[0]), float(c[1]), float(c[2])}; };
    m.base_color = rgb(t.diffuse);
    m.emissive = rgb(t.emission);
    const Rgb ks = rgb(t.specular), tf = rgb(t.transmittance);
    if (!is_finite(m.base_color) || !is_finite(m.emissive) || !is_finite(ks) || !is_finite(tf) ||
        !std::isfinite(t.shininess) || !std::isfinite(t.ior))
      fail(what + ": a colour, index or exponent is not finite");
    // Dissolve d is the opacity (tinyobjloader reads Tr as 1 - d; d wins when both are given).
    if (!std::isfinite(t.dissolve)) fail(what + ": d (or Tr) is not finite");
    const float d = std::clamp(float(t.dissolve), 0.0f, 1.0f);
    m.metallic = 0;
    // Emission leaves the front face only (the one the winding order makes counter-clockwise),
    // as MTL's Ke on a light quad means, unless --two-sided-emitters.
    m.emits_both_sides = m_options.two_sided_emitters;
    const bool mirror = t.illum == 3 || t.illum == 5;
    const bool transparency_model = t.illum == 4 || t.illum == 6 || t.illum == 7;
    // Ni <= 1 is no refractive index (tinyobjloader's default when absent is 1, and Maya writes
    // Ni 1.00 on every material): the glTF default 1.5 then sets the reflective layer's F0.
    const bool has_index = t.ior > 1.0f;
    // Glass needs d < 1, or a transmission filter Tf that a real index beside it makes
    // clear; illum 4/6/7 with d = 1 and no index (Maya: Tf 1 1 1, Ni 1.00, no d) is opaque.
    const bool glass = transparency_model && (d < 1 || (has_index && max_component(tf) > 0));
    if (mirror) {
      // A perfect mirror of reflectance Ks (a metal whose F0 is Ks); only Pr roughens it (Ns
      // describes the Phong highlight, not the ray-traced reflection).
      m.metallic = 1;
      m.roughness = std::clamp(float(t.roughness), 0.0f, 1.0f);
      m.base_color = ks;
    } else if (transparency_model) {
      // The ray-traced terms of illum 4-7: a smooth reflective layer of colour Ks over Kd (Ks
      // 0: none, a Lambertian surface), and, for glass, clear solid glass of index Ni tinted
      // by Tf covering 1 - d of the surface, as KHR_materials_transmission's factor.
      m.roughness = std::clamp(float(t.roughness), 0.0f, 1.0f);
      m.specular = max_component(ks) > 0 || glass ? 1.0f : 0.0f;
      if (max_component(ks) > 0) m.specular_color = ks;
      m.ior = has_index ? float(t.ior) : 1.5f;
      if (glass) {
        m.specular_color = {1, 1, 1};
        m.transmission = d < 1 ? 1 - d : 1.0f;
        m.thin_walled = false;
        // Tf tints what the glass transmits; Kd (the base colour) is the opaque share's.
        m.transmission_tint = max_component(tf) > 0 ? tf : Rgb{1, 1, 1};
      }
    } else if (t.roughness > 0 || t.metallic > 0 || !t.roughness_texname.empty() || !t.metallic_texname.empty()) {
      // PBR extension (Pr / Pm) given: it says what we want directly.
      m.roughness = std::clamp(float(t.roughness), 0.0f, 1.0f);
      m.metallic = std::clamp(float(t.metallic), 0.0f, 1.0f);
    } else if (max_component(ks) > 0 || !t.specular_texname.empty()) {
      m.roughness = roughness_from_phong(float(t.shininess));
    } else {
      // Kd only: the pure Lambertian that OBJ means, no dielectric specular layer.
      m.roughness = 1;
      m.specular = 0;
    }
    // d below 1 on a surface that is not glass is coverage (Blender's importer: Alpha = d,
    // blend mode BLEND; 3ds Max: Opacity), drawn stochastically per hit like glTF's BLEND.
    if (!glass && d < 1) {
      m.alpha_mode = AlphaMode::Blend;
      m.base_alpha = d;
    }
    load_textures(t, m, mirror, what);
    return m;
  }

  // Each texture key of `t`: loaded into `m` (a colour texture replaces its colour), or, for
  // what lensrender does not model, noted for one warning per key.
  void load_textures(const tinyobj::material_t& t, Material& m, bool mirror, const std::string& what) {
    auto load = [&](const std::string& name, const tinyobj::texture_option_t& opt, bool srgb, const char* key,
                    TextureRef& ref) {
      if (name.empty()) return false;
      ref.texture = texture_for(name, opt, srgb, what + " " + key, ref);
      return true;
    };
    if (mirror) {
      // The mirror's colour is Ks, so map_Ks is its colour texture; Kd has no part in it.
      if (load(t.specular_texname, t.specular_texopt, true, "map_Ks", m.base_color_texture)) m.base_color = {1, 1, 1};
      if (!t.diffuse_texname.empty()) note_ignored("map_Kd on a mirror (illum 3, 5)", t.name);
    } else {
      if (load(t.diffuse_texname, t.diffuse_texopt, true, "map_Kd", m.base_color_texture)) m.base_color = {1, 1, 1};
      if (load(t.specular_texname, t.specular_texopt, true, "map_Ks", m.specular_color_texture)) {
        m.specular_color = {1, 1, 1};
        m.specular = 1;
      }
    }
    if (load(t.emissive_texname, t.emissive_texopt, true, "map_Ke", m.emissive_texture)) m.emissive = {1, 1, 1};
    if (load(t.alpha_texname, t.alpha_texopt, false, "map_d", m.alpha_texture)) m.alpha_mode = AlphaMode::Blend;
    if (load(t.roughness_texname, t.roughness_texopt, false, "map_Pr", m.roughness_texture)) m.roughness = 1;
    if (load(t.metallic_texname, t.metallic_texopt, false, "map_Pm", m.metallic_texture)) m.metallic = 1;
    const std::pair<const std::string*, const char*> ignored[] = {
        {&t.bump_texname, "map_Bump/bump (bump map)"},     {&t.normal_texname, "norm (normal map)"},
        {&t.displacement_texname, "disp (displacement)"},   {&t.specular_highlight_texname, "map_Ns"},
        {&t.ambient_texname, "map_Ka (ambient)"},           {&t.reflection_texname, "refl (reflection map)"},
        {&t.sheen_texname, "map_Ps (sheen)"}};
    for (const auto& [name, key] : ignored)
      if (!name->empty()) note_ignored(key, t.name);
  }

  void note_ignored(const std::string& key, const std::string& material) {
    auto& names = m_ignored[key];
    if (std::find(names.begin(), names.end(), material) == names.end()) names.push_back(material);
  }

  // One warning per texture key that lensrender does not model, naming its materials.
  void warn_ignored() {
    for (const auto& [key, materials] : m_ignored) {
      std::string names;
      for (size_t i = 0; i < std::min<size_t>(3, materials.size()); ++i)
        names += (i ? ", " : "") + quote_input(materials[i]);
      if (materials.size() > 3) names += " and " + std::to_string(materials.size() - 3) + " more";
      warn(key + " is not modelled; ignored on " + std::to_string(materials.size()) + " material" +
           (materials.size() == 1 ? "" : "s") + " (" + names + ")");
    }
  }

  void add_shape(const tinyobj::shape_t& shape, const tinyobj::attrib_t& attrib) {
    const size_t n_v = attrib.vertices.size() / 3, n_n = attrib.normals.size() / 3, n_t = attrib.texcoords.size() / 2;
    const std::string what = "shape '" + shape.name + "'";
    // One mesh per material used by the shape.
    std::map<int, Mesh> by_material;
    std::map<int, std::unordered_map<uint64_t, uint32_t>> vertex_maps;  // (v, vt, vn) -> vertex
  std::map<int, bool> has_uv;
    size_t offset = 0;
    for (size_t f = 0; f < shape.mesh.num_face_vertices.size(); ++f) {
      const size_t fv = shape.mesh.num_face_vertices[f];
      int mat = f < shape.mesh.material_ids.size() ? shape.mesh.material_ids[f] : -1;
      if (mat >= int(m_scene.materials.size())) mat = -1;
      if (fv != 3) {  // tinyobjloader leaves degenerate polygons (< 3 vertices) as they are
        offset += fv;
        ++m_scene.stats.degenerate_triangles_skipped;
        continue;
      }
      Mesh& mesh = by_material[mat];
      auto& vmap = vertex_maps[mat];
      for (size_t k = 0; k < 3; ++k) {
        const tinyobj::index_t idx = shape.mesh.indices[offset + k];
        if (idx.vertex_index < 0 || size_t(idx.vertex_index) >= n_v)
          fail(what + " face " + std::to_string(f) + ": vertex index " + std::to_string(idx.vertex_index + 1) +
               " is out of range (" + std::to_string(n_v) + " vertices)");
        if (idx.texcoord_index >= 0 && size_t(idx.texcoord_index) >= n_t)
          fail(what + " face " + std::to_string(f) + ": texture coordinate index " +
               std::to_string(idx.texcoord_index + 1) + " is out of range (" + std::to_string(n_t) + ")");
        const uint64_t key = (uint64_t(uint32_t(idx.vertex_index)) << 42) ^
                             (uint64_t(uint32_t(idx.texcoord_index + 1)) << 21) ^ uint64_t(uint32_t(idx.normal_index + 1));
        auto [it, inserted] = vmap.try_emplace(key, uint32_t(mesh.positions.size()));
        if (inserted) {
          const size_t v = size_t(idx.vertex_index);
          const Vec3f p{float(attrib.vertices[3 * v]), float(attrib.vertices[3 * v + 1]), float(attrib.vertices[3 * v + 2])};
          if (!is_finite(p)) fail(what + ": vertex " + std::to_string(v + 1) + " is not finite");
          mesh.positions.push_back(p);
          // `v x y z r g b` (tinyobjloader keeps colours only when every vertex has them).
          if (attrib.colors.size() == attrib.vertices.size()) {
            const Rgb c{float(attrib.colors[3 * v]), float(attrib.colors[3 * v + 1]), float(attrib.colors[3 * v + 2])};
            if (!is_finite(c)) fail(what + ": the colour of vertex " + std::to_string(v + 1) + " is not finite");
            mesh.colors.push_back(c);
          }
          // A normal index out of range was a warning (ObjTextCheck): the geometric normal.
          if (idx.normal_index >= 0 && size_t(idx.normal_index) < n_n) {
            const size_t n = size_t(idx.normal_index);
            Vec3f nv{float(attrib.normals[3 * n]), float(attrib.normals[3 * n + 1]), float(attrib.normals[3 * n + 2])};
            const float len = length(nv);
            mesh.normals.push_back(len > 0 && std::isfinite(len) ? nv / len : Vec3f{});
          } else {
            mesh.normals.push_back({});  // zero: the accelerator falls back to the geometric normal
          }
          if (idx.texcoord_index >= 0) {
            const size_t t = size_t(idx.texcoord_index);
            mesh.texcoords[0].push_back({float(attrib.texcoords[2 * t]), 1 - float(attrib.texcoords[2 * t + 1])});
            has_uv[mat] = true;
          } else {
            mesh.texcoords[0].push_back({0, 0});
          }
        }
        mesh.indices.push_back(it->second);
      }
      offset += fv;
    }
    for (auto& [mat, mesh] : by_material) {
      if (std::all_of(mesh.normals.begin(), mesh.normals.end(), [](Vec3f n) { return n == Vec3f{}; })) mesh.normals.clear();
      if (!has_uv[mat]) mesh.texcoords[0].clear();
      mesh.material = mat;
      mesh.name = shape.name + "/" + (mat >= 0 ? m_scene.materials[size_t(mat)].name : std::string("default"));
      m_scene.stats.degenerate_triangles_skipped += remove_degenerate_triangles(mesh);
      if (!mesh.indices.empty()) {
        m_scene.meshes.push_back(std::move(mesh));
        m_mesh_object.push_back(int(m_scene.object_names.size()));
      }
    }
    m_scene.object_names.push_back(shape.name);
  }

  std::string m_path;
  fs::path m_dir;
  ObjLoadOptions m_options;
  Scene m_scene;
  std::vector<int> m_mesh_object;  // per mesh: its shape's index in Scene::object_names
  std::map<std::pair<std::string, bool>, int> m_textures;
  std::map<std::string, std::vector<std::string>> m_ignored;  // texture key -> materials using it
};

}  // namespace

Scene load_obj(const std::string& path, const ObjLoadOptions& options) {
  const std::string text = read_regular_file(path);
  Scene libraries;  // the material libraries read, ahead of the textures they name
  MtlFileReader mtl(fs::path(path).parent_path(), &libraries);
  Scene scene = ObjLoader(path, options).load(text, mtl);
  for (const std::string& file : scene.files_read) libraries.note_file_read(file);
  scene.files_read = std::move(libraries.files_read);
  return scene;
}

Scene load_obj_from_memory(std::string_view obj_text, std::string_view mtl_text, const std::string& path,
                           const ObjLoadOptions& options) {
  MtlTextReader mtl(mtl_text);
  return ObjLoader(path, options).load(obj_text, mtl);
}

}  // namespace lr
