#include "render/aov.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>

#include "camera/camera_factory.h"
#include "core/error.h"
#include "render/materials.h"

namespace lr {

namespace {

// Squares at or above the fixed-point sums' sample limit are held just below it (a sample
// of 5e5 film units; the variance of such a pixel is then a lower bound).
constexpr float kMaxSquare = 0x1.fffffep37f;

}  // namespace

std::string AovSelection::list() const {
  std::string out;
  auto add = [&](bool on, const char* name) {
    if (on) out += (out.empty() ? "" : ",") + std::string(name);
  };
  add(depth, "Z");
  add(normal, "N");
  add(albedo, "albedo");
  add(position, "P");
  add(ids, "id");
  add(coc, "coc");
  add(variance, "variance");
  add(sample_count, "spp");
  return out;
}

AovSelection parse_aov_selection(const std::string& list, const std::string& camera) {
  AovSelection s;
  if (camera == "pinhole") s.pinhole_camera = true;
  else if (camera != "render") throw InputError::for_option("--aov-camera", "expected render or pinhole, got '" + camera + "'");
  if (list.empty()) {
    if (s.pinhole_camera) throw InputError::for_option("--aov-camera", "needs --aov");
    return s;
  }
  std::stringstream in(list);
  for (std::string name; std::getline(in, name, ',');) {
    if (name == "Z") s.depth = true;
    else if (name == "N") s.normal = true;
    else if (name == "albedo") s.albedo = true;
    else if (name == "P") s.position = true;
    else if (name == "id") s.ids = true;
    else if (name == "coc") s.coc = true;
    else if (name == "variance") s.variance = true;
    else if (name == "spp") s.sample_count = true;
    else if (name == "all") s.depth = s.normal = s.albedo = s.position = s.ids = s.coc = s.variance = s.sample_count = true;
    else
      throw InputError::for_option("--aov", "unknown AOV '" + name +
                                                "' (expected a comma-separated list of Z, N, albedo, P, id, coc, variance, spp, all)");
  }
  if (list.back() == ',') throw InputError::for_option("--aov", "empty name in '" + list + "'");
  return s;
}

int AovLayout::add(const std::string& name, Kind kind) {
  m_names.push_back(name);
  m_kinds.push_back(kind);
  return int(m_names.size()) - 1;
}

AovLayout::AovLayout(const AovSelection& s) : m_selection(s) {
  if (s.depth || s.normal || s.albedo || s.position || s.ids) m_hit = add("hit");
  if (s.depth) m_depth = add("Z");
  if (s.normal) m_normal = add("N.X"), add("N.Y"), add("N.Z");
  if (s.albedo) m_albedo = add("albedo.R"), add("albedo.G"), add("albedo.B");
  if (s.position) m_position = add("P.X"), add("P.Y"), add("P.Z");
  if (s.ids) m_ids = add("objectId"), add("materialId");
  if (s.coc) m_coc = add("coc"), m_coc_hit = add("coc.hit");
  if (s.variance) {
    m_square = add("square.R"), add("square.G"), add("square.B");
    m_square_weight = add("square.weight", Kind::SquaredWeight);
  }
  if (s.sample_count) m_count = add("spp", Kind::Count);
}

std::vector<std::string> AovLayout::channel_names() const {
  std::vector<std::string> names;
  const AovSelection& s = m_selection;
  if (s.depth) names.push_back("Z");
  if (s.normal) names.insert(names.end(), {"N.X", "N.Y", "N.Z"});
  if (s.albedo) names.insert(names.end(), {"albedo.R", "albedo.G", "albedo.B"});
  if (s.position) names.insert(names.end(), {"P.X", "P.Y", "P.Z"});
  if (s.ids) names.insert(names.end(), {"objectId", "materialId"});
  if (s.coc) names.push_back("coc");
  if (s.variance) names.insert(names.end(), {"variance.R", "variance.G", "variance.B"});
  if (s.sample_count) names.push_back("spp");
  return names;
}

std::vector<float> AovImage::plane(const std::string& name) const {
  std::vector<float> out;
  for (size_t c = 0; c < channels.size(); ++c)
    if (channels[c] == name) {
      const size_t n = size_t(width) * size_t(height);
      out.resize(n);
      for (size_t i = 0; i < n; ++i) out[i] = pixels[i * channels.size() + c];
    }
  return out;
}

struct AovDeveloper {
  // One pixel's channels, in channel_names() order.
  static void develop(const AovLayout& l, const PixelSums& colour, std::span<const FixedSum> slots, float* out) {
    const AovSelection& s = l.m_selection;
    const double hit = l.m_hit >= 0 ? slots[size_t(l.m_hit)].to_double() : 0.0;
    auto mean = [&](int slot, double weight, float none) {
      return weight > 0 ? float(slots[size_t(slot)].to_double() / weight) : none;
    };
    if (s.depth) *out++ = mean(l.m_depth, hit, std::numeric_limits<float>::infinity());
    for (int c = 0; c < 3 && s.normal; ++c) *out++ = mean(l.m_normal + c, hit, 0);
    for (int c = 0; c < 3 && s.albedo; ++c) *out++ = mean(l.m_albedo + c, hit, 0);
    for (int c = 0; c < 3 && s.position; ++c) *out++ = mean(l.m_position + c, hit, 0);
    for (int c = 0; c < 2 && s.ids; ++c) *out++ = mean(l.m_ids + c, hit, -1);
    if (s.coc) *out++ = mean(l.m_coc, slots[size_t(l.m_coc_hit)].to_double(), 0);
    if (s.variance) {
      // Var(sum w L / W) = sum(w^2) / W^2 Var(L), and with reliability weights
      // Var(L) ~ (sum(w L^2) / W - m^2) W^2 / (W^2 - sum(w^2)) (unbiased): so
      // Var(mean) = (sum(w L^2) / W - m^2) sum(w^2) / (W^2 - sum(w^2)); 0 for one sample.
      const double w = colour.weight.to_double(), w2 = slots[size_t(l.m_square_weight)].to_double();
      const FixedSum* sums[3] = {&colour.r, &colour.g, &colour.b};
      for (int c = 0; c < 3; ++c) {
        const double denominator = w * w - w2;
        if (!(w > 0) || !(denominator > 0)) {
          *out++ = 0;
          continue;
        }
        const double m = sums[c]->to_double() / w;
        const double spread = std::max(0.0, slots[size_t(l.m_square + c)].to_double() / w - m * m);
        *out++ = float(spread * w2 / denominator);
      }
    }
    if (s.sample_count) *out++ = float(slots[size_t(l.m_count)].to_double());
  }
};

AovImage develop_aovs(const Accumulator& sums, const AovLayout& layout) {
  LR_CHECK(sums.aov_slots() == layout.slots());
  AovImage image;
  image.width = sums.width();
  image.height = sums.height();
  image.channels = layout.channel_names();
  const size_t n = size_t(image.width) * size_t(image.height), channels = image.channels.size();
  image.pixels.resize(n * channels);
  for (size_t i = 0; i < n; ++i)
    AovDeveloper::develop(layout, sums.pixels()[i], sums.aov_slots_of(i), image.pixels.data() + i * channels);
  return image;
}

AovRecorder::AovRecorder(const Accel& accel, const MaterialTable& materials, const AovLayout& layout,
                         const Camera& render_camera, const RealisticCamera* lens)
    : m_accel(accel), m_materials(materials), m_layout(layout) {
  const Mat4& world_from_film =
      lens ? lens->world_from_camera : std::visit([](const auto& c) -> const Mat4& { return c.world_from_camera; }, render_camera);
  m_film_from_world = inverse_affine(world_from_film);
  if (layout.selection().pinhole_camera) {
    LR_CHECK(lens);
    m_pinhole = make_pinhole_matching(*lens);
  }
  if (layout.selection().coc && lens) m_spot.emplace(*lens);
}

void AovRecorder::record_hit(const Ray3f& ray, const std::optional<Hit>& hit, float* out) const {
  const AovLayout& l = m_layout;
  if (!hit) return;
  const SurfaceInteraction si = m_accel.interaction(ray, *hit);
  const Vec3f p = si.position;
  if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z))) return;
  if (l.m_hit >= 0) out[l.m_hit] = 1;
  // Depth along the optical axis from the film plane (camera space looks down -Z).
  if (l.m_depth >= 0) out[l.m_depth] = float(-m_film_from_world.apply_point(vec_cast<double>(p)).z);
  if (l.m_normal >= 0)
    for (int c = 0; c < 3; ++c) out[l.m_normal + c] = si.shading_normal[c];
  if (l.m_albedo >= 0) {
    const Rgb base = m_materials.bsdf_at(si).base_color;
    for (int c = 0; c < 3; ++c) out[l.m_albedo + c] = base[c];
  }
  if (l.m_position >= 0)
    for (int c = 0; c < 3; ++c) out[l.m_position + c] = p[c];
  if (l.m_ids >= 0) {
    out[l.m_ids] = float(m_accel.scene().instances[si.instance].object);
    out[l.m_ids + 1] = float(si.material);
  }
  if (l.m_coc >= 0 && m_spot) {
    if (const std::optional<double> d = m_spot->diameter_mm(p)) {
      out[l.m_coc] = float(*d);
      out[l.m_coc_hit] = 1;
    }
  } else if (l.m_coc >= 0) {
    out[l.m_coc_hit] = 1;  // no lens: a pinhole's spot, 0
  }
}

void AovRecorder::record(std::span<const CameraSample> samples, std::span<const std::optional<CameraRay>> rays,
                         std::span<const std::optional<Hit>> hits, std::span<const Rgb> values, std::span<const bool> kept,
                         std::span<float> out) const {
  const size_t slots = size_t(m_layout.slots()), count = samples.size();
  std::fill(out.begin(), out.begin() + ptrdiff_t(count * slots), 0.0f);
  if (m_layout.selection().geometric()) {
    if (m_pinhole) {
      // The matched pinhole through the same raster positions: every ray leaves it.
      std::array<std::optional<CameraRay>, kCameraRayBatch> pinhole_rays;
      std::array<Ray3f, kCameraRayBatch> primary;
      std::array<std::optional<Hit>, kCameraRayBatch> pinhole_hits;
      LR_CHECK(count <= size_t(kCameraRayBatch));
      generate_rays_batch(*m_pinhole, samples, std::span(pinhole_rays.data(), count));
      for (size_t k = 0; k < count; ++k) primary[k] = {pinhole_rays[k]->origin, pinhole_rays[k]->direction};
      m_accel.intersect_coherent(std::span(primary.data(), count), std::span(pinhole_hits.data(), count));
      for (size_t k = 0; k < count; ++k) record_hit(primary[k], pinhole_hits[k], out.data() + k * slots);
    } else {
      size_t traced = 0;
      for (size_t k = 0; k < count; ++k)
        if (const std::optional<CameraRay>& cr = rays[k]) {
          record_hit({cr->origin, cr->direction}, hits[traced++], out.data() + k * slots);
        }
    }
  }
  const AovLayout& l = m_layout;
  for (size_t k = 0; k < count; ++k) {
    float* o = out.data() + k * slots;
    if (!kept[k]) {
      // A dropped colour sample is in no colour sum: nor in the variance's or the count.
      if (l.m_square >= 0) o[l.m_square] = o[l.m_square + 1] = o[l.m_square + 2] = o[l.m_square_weight] = 0;
      continue;
    }
    if (l.m_square >= 0) {
      for (int c = 0; c < 3; ++c) o[l.m_square + c] = std::min(values[k][c] * values[k][c], kMaxSquare);
      o[l.m_square_weight] = 1;
    }
    if (l.m_count >= 0) o[l.m_count] = 1;
  }
}

}  // namespace lr
