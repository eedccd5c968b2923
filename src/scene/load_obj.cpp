#include "scene/load_obj.h"

#include <tiny_obj_loader.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>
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

class ObjLoader {
 public:
  ObjLoader(const std::string& path, const ObjLoadOptions& options) : m_path(path), m_options(options) {
    m_scene.path = path;
    m_dir = fs::path(path).parent_path();
  }

  Scene load() {
    if (!(m_options.scene_scale_m > 0) || !std::isfinite(m_options.scene_scale_m))
      throw InputError::for_option("--scene-scale", "must be a positive number of metres per unit");
    std::error_code ec;
    if (!fs::is_regular_file(m_path, ec)) fail("file not found");
    tinyobj::ObjReaderConfig config;
    config.triangulate = true;
    config.vertex_color = false;
    config.mtl_search_path = m_dir.string();
    tinyobj::ObjReader reader;
    if (!reader.ParseFromFile(m_path, config)) fail("invalid OBJ: " + trim(reader.Error()));
    forward_warnings(reader.Warning());
    const tinyobj::attrib_t& attrib = reader.GetAttrib();
    for (size_t i = 0; i < reader.GetMaterials().size(); ++i)
      m_scene.materials.push_back(convert_material(reader.GetMaterials()[i]));
    for (const tinyobj::shape_t& shape : reader.GetShapes()) add_shape(shape, attrib);

    const Mat4 world = Mat4::scale({m_options.scene_scale_m, m_options.scene_scale_m, m_options.scene_scale_m});
    for (size_t i = 0; i < m_scene.meshes.size(); ++i) {
      const Mesh& mesh = m_scene.meshes[i];
      m_scene.instances.push_back({int(i), world});
      m_scene.stats.triangles += mesh.indices.size() / 3;
    }
    if (m_scene.stats.triangles == 0) warn("the scene has no triangles");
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

  void forward_warnings(const std::string& w) {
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
      tex = make_texture(read_image(file), file, srgb);
    }
    tex.wrap_s = tex.wrap_t = opt.clamp ? WrapMode::ClampToEdge : WrapMode::Repeat;
    m_scene.textures.push_back(std::move(tex));
    return m_textures[key] = int(m_scene.textures.size() - 1);
  }

  Material convert_material(const tinyobj::material_t& t) {
    Material m;
    m.name = t.name;
    const std::string what = "material '" + t.name + "'";
    m.base_color = {float(t.diffuse[0]), float(t.diffuse[1]), float(t.diffuse[2])};
    m.emissive = {float(t.emission[0]), float(t.emission[1]), float(t.emission[2])};
    if (!is_finite(m.base_color) || !is_finite(m.emissive) || !std::isfinite(t.shininess))
      fail(what + ": a colour or exponent is not finite");
    m.metallic = 0;
    // Emission leaves the front face only (the one the winding order makes counter-clockwise),
    // as MTL's Ke on a light quad means, unless --two-sided-emitters.
    m.emits_both_sides = m_options.two_sided_emitters;
    const bool mirror = t.illum == 3 || t.illum == 5;
    const bool glass = t.illum == 4 || t.illum == 6 || t.illum == 7;
    if (mirror || glass) {
      // The ray-traced terms of illum 3-7 are perfect: a mirror (reflectance Ks, as a metal
      // whose F0 is Ks) or clear glass of index Ni tinted by Tf. Ns is left to the Phong
      // highlight it describes; only Pr (the PBR extension) roughens them.
      m.roughness = std::clamp(float(t.roughness), 0.0f, 1.0f);
      m.specular = 1;
      if (mirror) {
        m.metallic = 1;
        m.base_color = {float(t.specular[0]), float(t.specular[1]), float(t.specular[2])};
        if (!is_finite(m.base_color)) fail(what + ": Ks is not finite");
      } else {
        m.transmission = 1;
        m.thin_walled = false;
        // tinyobjloader's defaults when absent: Ni 1, Tf 0 0 0; neither makes sense for glass.
        m.ior = t.ior > 1.0f && std::isfinite(t.ior) ? float(t.ior) : 1.5f;
        const Rgb tf{float(t.transmittance[0]), float(t.transmittance[1]), float(t.transmittance[2])};
        if (!is_finite(tf)) fail(what + ": Tf is not finite");
        m.base_color = max_component(tf) > 0 ? tf : Rgb{1, 1, 1};
      }
    } else if (t.roughness > 0 || t.metallic > 0) {
      // PBR extension (Pr / Pm) given: it says what we want directly.
      m.roughness = std::clamp(float(t.roughness), 0.0f, 1.0f);
      m.metallic = std::clamp(float(t.metallic), 0.0f, 1.0f);
    } else if (std::max({t.specular[0], t.specular[1], t.specular[2]}) > 0) {
      m.roughness = roughness_from_phong(float(t.shininess));
    } else {
      // Kd only: the pure Lambertian that OBJ means, no dielectric specular layer.
      m.roughness = 1;
      m.specular = 0;
    }
    if (!t.diffuse_texname.empty() && !mirror && !glass)
      m.base_color_texture.texture =
          texture_for(t.diffuse_texname, t.diffuse_texopt, true, what + " map_Kd", m.base_color_texture);
    if (!t.emissive_texname.empty())
      m.emissive_texture.texture =
          texture_for(t.emissive_texname, t.emissive_texopt, true, what + " map_Ke", m.emissive_texture);
    return m;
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
        if (idx.normal_index >= 0 && size_t(idx.normal_index) >= n_n)
          fail(what + " face " + std::to_string(f) + ": normal index " + std::to_string(idx.normal_index + 1) +
               " is out of range (" + std::to_string(n_n) + " normals)");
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
          if (idx.normal_index >= 0) {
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
      if (!mesh.indices.empty()) m_scene.meshes.push_back(std::move(mesh));
    }
  }

  std::string m_path;
  fs::path m_dir;
  ObjLoadOptions m_options;
  Scene m_scene;
  std::map<std::pair<std::string, bool>, int> m_textures;
};

}  // namespace

Scene load_obj(const std::string& path, const ObjLoadOptions& options) { return ObjLoader(path, options).load(); }

}  // namespace lr
