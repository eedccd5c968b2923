// Cameras: film sample -> world ray + weight (../shared/DESIGN.md §1, §4).
//  - RealisticCamera traces the real lens (Kolb et al. 1995); the ray weight is the
//    film irradiance per unit scene radiance, so the image is in physical units.
//  - PinholeCamera and ThinLensCamera share the realistic camera's placement and field of
//    view, for comparisons; their weight is 1 (the image is radiance).
// World space is metres; camera space looks down -Z with +Y up and +X right; the film
// centre sits at the camera origin. Raster (0,0) is the top-left corner of the image,
// and the image comes out upright and unmirrored.
#pragma once
#include <memory>
#include <optional>
#include <span>
#include <variant>
#include <vector>

#include "core/transform.h"
#include "core/vec.h"
#include "optics/glass.h"
#include "optics/lens_system.h"

namespace lr {

struct FilmGeometry {
  int width_px = 0, height_px = 0;
  double diagonal_mm = 43.27;  // 36 x 24 mm full frame
  double width_mm() const;     // width = sqrt(diag^2 / (1 + (h/w)^2))
  double height_mm() const;
};

struct CameraSample {
  Vec2d raster;  // continuous pixel coordinates in [0, W) x [0, H)
  Vec2d lens;    // [0,1)^2, for the aperture / rear element
  // The spectral realistic camera traces its lens at this wavelength (issue 9); the others
  // ignore it.
  double wavelength_nm = kWavelengthD_nm;
};

struct CameraRay {
  Vec3f origin;     // world, metres
  Vec3f direction;  // world, unit
  float weight = 0; // realistic: irradiance per radiance (sr); pinhole / thin lens: 1
  // Realistic camera: the density with which its film point (uniform over the film) and
  // rear-plane point were drawn, per unit etendue at the film side: p_film p_rear d^2 /
  // cos^4 θ (1/mm^4; Kolb et al. 1995: dG = cos^4 θ dA_film dA_rear / d^2). The ray's
  // weight without the iris mask is p_film / this. Bidirectional path tracing's weights read
  // it (CameraImportance::pdf_direction_of_sample). Pinhole and thin lens: 0.
  double pdf_per_etendue = 0;
};

enum class LensSampling { RearElement, ExitPupil };

class ExitPupilSampler;  // pupils/exit_pupil.h
class EntrancePupilBounds;  // pupils/entrance_pupil.h

struct PinholeCamera {
  Mat4 world_from_camera;  // at the pinhole
  double tan_half_width = 1, tan_half_height = 1;
  FilmGeometry film;
};

struct ThinLensCamera {
  Mat4 world_from_camera;  // at the lens centre
  double tan_half_width = 1, tan_half_height = 1;
  double aperture_radius_m = 0;
  double focus_distance_m = 1;  // from the lens plane
  FilmGeometry film;
};

struct RealisticCamera {
  Mat4 world_from_camera;  // at the film centre
  std::shared_ptr<const LensSystem> lens;
  FilmGeometry film;
  LensSampling sampling = LensSampling::RearElement;
  // LensSampling::ExitPupil: the tables, or for a dispersive lens one set per wavelength band
  // (pupil_band_of) in pupil_bands.
  std::shared_ptr<const ExitPupilSampler> pupil;
  std::vector<std::shared_ptr<const ExitPupilSampler>> pupil_bands;
  // Spectral: every camera sample carries its own wavelength, the lens is traced at it and
  // the renderer weights the sample's RGB radiance by the channel sensitivities there
  // (core/spectrum.h). make_realistic_camera turns it on for a lens that disperses.
  bool spectral = false;
  // Light tracing's joins draw lens points inside these (camera_importance.h). Optional: a
  // CameraImportance builds its own without them; add_entrance_pupil_bounds builds them once
  // for a camera that renders many times.
  std::shared_ptr<const EntrancePupilBounds> entrance;
};

using Camera = std::variant<PinholeCamera, ThinLensCamera, RealisticCamera>;

// nullopt when the ray dies inside the lens (the sample then counts as zero).
std::optional<CameraRay> generate_ray(const Camera& camera, const CameraSample& sample);
// Whether camera samples need a wavelength (a spectral realistic camera).
bool camera_is_spectral(const Camera& camera);

// rays[i] = generate_ray(camera, samples[i]) for every i (the spans have equal sizes), up to
// rounding: the realistic camera draws the rear-plane points as generate_ray does and
// traces them kCameraRayBatch at a time with LensSystem::trace_from_film_batch, whose
// vectorised arithmetic may round differently (same fates, rays equal to about 1e-12 mm).
// Several times cheaper per ray than generate_ray: use it wherever many rays are needed.
inline constexpr int kCameraRayBatch = LensRayBatch::kCapacity;
void generate_rays_batch(const Camera& camera, std::span<const CameraSample> samples,
                         std::span<std::optional<CameraRay>> rays);

// --- the realistic camera's lens-frame steps, for tests, statistics and tools ---
// Film point (mm, lens frame, z = 0) that a raster position maps to. The lens inverts the
// image, so raster right/up go to film -x/-y: the picture comes out upright and unmirrored.
Vec2d film_point_mm(const RealisticCamera& camera, Vec2d raster);
struct LensCameraRay {
  LensRay ray;    // leaving the front element, lens frame (mm, +z toward the scene)
  double weight;  // film irradiance per unit radiance (sr), Kolb et al. 1995 eq. 4
  Vec2d rear_point_mm;      // where it was aimed on the rear-vertex plane
  double rear_pdf_per_mm2;  // the density that point was drawn with
  double cos_theta;         // of the film -> rear ray with the axis
};
// Samples a rear-plane point for film_point_mm with the camera's LensSampling and traces it
// (at wavelength_nm when the camera is spectral, else at the d line); nullopt when the ray
// dies in the lens or no rear point can be drawn. With lens reflections, lens_path (when
// given) receives the internal path the ray took and its probability (optics/lens_system.h).
std::optional<LensCameraRay> generate_lens_ray(const RealisticCamera& camera, Vec2d film_point_mm, Vec2d lens_sample,
                                               double wavelength_nm = kWavelengthD_nm, LensPath* lens_path = nullptr);
// Density (1/mm^2) with which generate_lens_ray draws rear-vertex-plane point rear_point_mm
// for film_point_mm (0 where it never draws it): what bidirectional path tracing's weights
// need of the camera's own sampling (render/bdpt.h).
double rear_point_pdf(const RealisticCamera& camera, Vec2d film_point_mm, Vec2d rear_point_mm,
                      double wavelength_nm = kWavelengthD_nm);

}  // namespace lr
