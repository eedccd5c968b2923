// AOVs (issue 24, docs/aov.md): per-pixel ground truth next to the image — depth, normal,
// albedo, position, object and material ids, the lens's defocus (coc), the variance of the
// pixel mean and the sample count.
//
// Each AOV is a set of per-pixel sums kept by the film next to the colour sums, in the same
// exact fixed point (accumulator.h): a sample adds w a for every value a it carries, w its
// filter weight, so threads, passes, shards, checkpoints and merges give the same bits as
// for the colour. A pixel's AOV is the weighted mean over its samples, which is what the
// defocused image sees through a real lens: at a blurred edge the depth is a mix of the
// near and the far surface, as the colour is.
//  - Geometric AOVs (Z, N, albedo, P, ids) average over the samples whose AOV ray hit a
//    surface (their weight is a sum of its own); a pixel where none did gets Z = +inf,
//    ids -1 and 0 elsewhere. The AOV ray is the camera ray (through the real lens), or with
//    --aov-camera pinhole the matched pinhole's ray through the same raster position, which
//    gives sharp ground truth (as ISET3d does); coc is always the real lens's.
//  - variance.R/G/B: the variance of the pixel mean, from sum(w L^2) and sum(w^2) beside
//    the colour sums (unbiased for independent samples with reliability weights).
//  - spp: the number of colour samples the pixel's mean holds (those that landed in it).
// None of them draws from the sampler: an AOV render's colour is the same image bit for bit.
#pragma once
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "camera/camera.h"
#include "camera/defocus_spot.h"
#include "core/transform.h"
#include "core/vec.h"
#include "render/accumulator.h"
#include "scene/accel.h"

namespace lr {

class MaterialTable;

// What --aov asked for, and --aov-camera.
struct AovSelection {
  bool depth = false;     // Z
  bool normal = false;    // N.X/Y/Z
  bool albedo = false;    // albedo.R/G/B
  bool position = false;  // P.X/Y/Z
  bool ids = false;       // objectId, materialId
  bool coc = false;       // coc
  bool variance = false;  // variance.R/G/B
  bool sample_count = false;  // spp
  bool pinhole_camera = false;  // --aov-camera pinhole
  bool any() const { return geometric() || variance || sample_count; }
  bool geometric() const { return depth || normal || albedo || position || ids || coc; }
  // The list as --aov takes it, in the canonical order ("Z,N,coc"; "" for none).
  std::string list() const;
  friend bool operator==(const AovSelection&, const AovSelection&) = default;
};
// Parses --aov's comma-separated names (Z, N, albedo, P, id, coc, variance, spp, all) and
// --aov-camera (render | pinhole). Throws InputError naming the option.
AovSelection parse_aov_selection(const std::string& list, const std::string& camera);

// Which per-pixel sums (slots) an AOV selection keeps, in order.
class AovLayout {
 public:
  enum class Kind : unsigned char {
    Weighted,        // adds w a
    SquaredWeight,   // adds w^2 a (a is 1 or 0)
    Count,           // adds a to the pixel the sample lies in, whatever the filter
  };
  AovLayout() = default;
  explicit AovLayout(const AovSelection& selection);
  int slots() const { return int(m_names.size()); }
  const std::string& slot_name(int slot) const { return m_names[size_t(slot)]; }
  Kind kind(int slot) const { return m_kinds[size_t(slot)]; }
  const AovSelection& selection() const { return m_selection; }
  // The output channels (EXR names), in order.
  std::vector<std::string> channel_names() const;

 private:
  friend class AovRecorder;
  friend struct AovDeveloper;
  int add(const std::string& name, Kind kind = Kind::Weighted);
  AovSelection m_selection;
  std::vector<std::string> m_names;
  std::vector<Kind> m_kinds;
  // First slot of each AOV (-1 when absent).
  int m_hit = -1, m_depth = -1, m_normal = -1, m_albedo = -1, m_position = -1, m_ids = -1, m_coc = -1, m_coc_hit = -1,
      m_square = -1, m_square_weight = -1, m_count = -1;
};

// The AOV channels of an image, interleaved (channel_names().size() floats per pixel), top
// row first.
struct AovImage {
  int width = 0, height = 0;
  std::vector<std::string> channels;
  std::vector<float> pixels;
  // Channel `name` as a plane (empty when absent).
  std::vector<float> plane(const std::string& name) const;
};
AovImage develop_aovs(const Accumulator& sums, const AovLayout& layout);

// Computes each camera sample's AOV slot values (on the render's worker threads; const).
class AovRecorder {
 public:
  // render_camera: the camera the colour is rendered with; lens: the image's real lens
  // (Z is measured along its axis from its film plane, coc is traced through it; null: Z
  // from the render camera's origin and coc 0).
  AovRecorder(const Accel& accel, const MaterialTable& materials, const AovLayout& layout, const Camera& render_camera,
              const RealisticCamera* lens);
  int slots() const { return m_layout.slots(); }
  // The slot values of a chunk's samples (samples.size() * layout.slots() floats into out):
  // rays and hits the render's camera rays and their closest hits (hits compacted over the
  // rays that passed, as the renderer traces them), values the colour samples, kept[k]
  // whether sample k went into the film.
  void record(std::span<const CameraSample> samples, std::span<const std::optional<CameraRay>> rays,
              std::span<const std::optional<Hit>> hits, std::span<const Rgb> values, std::span<const bool> kept,
              std::span<float> out) const;

 private:
  void record_hit(const Ray3f& ray, const std::optional<Hit>& hit, float* out) const;
  const Accel& m_accel;
  const MaterialTable& m_materials;
  const AovLayout& m_layout;
  Mat4 m_film_from_world;
  std::optional<Camera> m_pinhole;  // --aov-camera pinhole: the matched PinholeCamera
  std::optional<DefocusSpot> m_spot;       // coc
};

}  // namespace lr
