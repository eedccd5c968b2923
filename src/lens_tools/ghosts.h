// Ghosts (issue 26, docs/lens-flare.md): the images that light reflected twice inside the
// lens forms on the film, from first-order optics and by tracing.
//
// Paraxial ghost table: for every pair of surfaces i < j (file order), light from an
// on-axis point at infinity refracts through the surfaces in front of j, reflects at j,
// runs back to i, reflects there and refracts through the rest to the film. In the
// ray-transfer (y, n u) form (u = dy/ds, s the axial coordinate toward the film), with the
// convention that the index is negative while light runs toward the scene (Welford,
// Aberrations of Optical Systems, §2.5: a mirror is a refraction into -n), every step is
//   translation by ds in index n: [[1, ds / n], [0, 1]];  refraction n1 -> n2 at curvature c:
//   [[1, 0], [-(n2 - n1) c, 1]]  (a reflection: n2 = -n1).
// The product M maps the incoming ray (y0, 0) to the film, so the ghost is a disk of radius
// |M_00| y_max about the axis, y_max the largest entrance height that passes every clear
// aperture and the stop on the way (paraxially); it focuses where the leaving ray crosses
// the axis. Its energy relative to the direct image is R_i R_j (normal incidence, coatings
// included) times the transmittances 1 - R of its other crossings over those of the direct
// path, times the ratio of the two beams' areas (y_max / y_max,direct)^2.
#pragma once
#include <array>
#include <optional>
#include <vector>

#include "optics/lens_system.h"

namespace lr {

struct GhostPrediction {
  int first = 0, second = 0;        // the surfaces i < j it reflects at (j first, then i)
  double film_radius_mm = 0;        // |M_00| y_max: the ghost disk's radius on the film
  double magnification = 0;         // M_00: film height per entrance height
  std::optional<double> focus_z_mm; // where it focuses (lens frame, film at 0, + toward the scene); none when collimated
  double entrance_radius_mm = 0;    // y_max: the beam that passes its path
  double relative_energy = 0;       // energy of the ghost / energy of the direct image
  double reflectance_i = 0, reflectance_j = 0;  // at normal incidence, at the wavelength
};

// Every pair with reflectance at both surfaces, at the lens's film distance and stop, at
// wavelength_nm (coatings as the lens has them: LensSystem::set_reflections). Pairs whose
// beam is blocked paraxially are left out.
std::vector<GhostPrediction> predict_ghosts(const LensSystem& lens, double wavelength_nm = 550);

// Traced ghosts of a point at infinity at field angle field_deg (in the x-z plane): a
// collimated beam over the front cap, traced scene -> film with at most two reflections (the
// lens's coatings; reflections forced on), each ray's film point kept by the pair of
// surfaces it reflected at.
struct TracedGhost {
  int first = 0, second = 0;       // as GhostPrediction (second < first: the order traced is j, then i)
  double energy = 0;               // sum of weights per unit incident power over the front cap
  Vec2d centroid_mm{0, 0};         // weighted, on the film
  double rms_radius_mm = 0;        // about the centroid
  long long rays = 0;
};
struct GhostTrace {
  std::vector<TracedGhost> ghosts;  // pairs that some ray followed
  double direct_energy = 0;         // rays with no reflection
  // Film points (mm) and weights of the ghost rays, for images.
  std::vector<Vec2d> film_points;
  std::vector<double> weights;
};
// beam_radius_mm > 0 narrows the beam to that radius about the axis (on the front plane),
// for ghosts of a stopped-down lens; 0: the whole front cap.
GhostTrace trace_ghosts(const LensSystem& lens, double field_deg, int rays_per_side, double wavelength_nm = 550,
                        uint64_t seed = 1, double beam_radius_mm = 0);

// The film image of a point light at infinity at field angle field_deg (the light in the
// x-z plane toward +x), ghosts only (`lens plot --what ghosts`): for every pair of surfaces
// with reflectance at both (and the film plane with a sensor reflectance), a collimated
// beam over the front cap (a jittered grid) traced scene -> film along that ghost's path
// (LensSystem::trace_from_scene_along, the lens's coatings), each ray's weight splatted
// bilinearly into the pixel grid. One channel per wavelength; a dispersive lens is traced
// at each one.
struct GhostImageOptions {
  double field_deg = 0;
  double film_diagonal_mm = 43.27;  // the image is the 3:2 film of this diagonal
  int width_px = 240;               // height: 2/3 of it
  int rays_per_side = 300;          // grid across the beam's diameter, per ghost and wavelength
  std::vector<double> wavelengths_nm{610, 550, 465};  // the picture's red, green and blue
  std::optional<std::array<int, 2>> only_pair;        // {i, j}: that ghost alone
  uint64_t seed = 1;
};
struct GhostImage {
  int width_px = 0, height_px = 0;
  double pixel_mm = 0;
  // Row-major, row 0 at the top, in the picture's orientation (film -x to the right, film
  // -y up, as the camera shows it; camera.h). Each value: the ghost power landing in the
  // pixel per mm^2, over the power of the direct image (the unreflected beam that reaches
  // the film, at that wavelength).
  std::vector<std::vector<double>> channels;  // one per GhostImageOptions::wavelengths_nm
  // Per ghost at the wavelength nearest 550 nm, brightest first: energy relative to the
  // direct image, centroid and RMS radius on the film (the whole film plane, not only the
  // picture), rays that reached it.
  std::vector<TracedGhost> ghosts;
  double stats_wavelength_nm = 550;
};
GhostImage render_ghost_image(const LensSystem& lens, const GhostImageOptions& options);
// Film point (mm) of the centre of pixel (col, row).
Vec2d ghost_image_pixel_centre_mm(const GhostImage& image, int col, int row);

// A meridional fan of one ghost path for drawings: collimated rays from a point at infinity
// at field_deg in the y-z plane (the light toward +y), at heights across the front cap,
// traced along the path that reflects at surface `second` then `first` (scene -> film
// order, first < second; second = surface count: the film plane). Of the rays that reach
// the film within film_radius_mm of the axis, `rays` evenly spaced ones; each as its
// polyline in the lens frame (mm): a start `lead_mm` in front of the front cap along the
// ray, every surface hit, the film point.
std::vector<std::vector<Vec3d>> trace_ghost_fan(const LensSystem& lens, int first, int second, double field_deg,
                                                int rays, double film_radius_mm, double wavelength_nm = 550,
                                                double lead_mm = 1000);

}  // namespace lr
