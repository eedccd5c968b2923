// Pictures of a lens (issue 5): the cross-section to scale with meridional ray fans, and an
// oblique 3D view of where a sample of rays meets each surface. These replace the MATLAB
// plots of the seed's debugging; everything is traced with LensSystem::trace_from_film, so
// the pictures show exactly what the renderer's camera does.
// Lens frame as in lens_system.h: film at z = 0, +z toward the scene, mm.
#pragma once
#include <string>
#include <vector>

#include "core/vec.h"
#include "optics/lens_system.h"

namespace lr {

// Axial position of a surface's cap at distance height_mm from the axis (heights beyond
// |R| are clamped to the equator). For R > 0 the cap bends toward the film off axis.
double surface_z_at_height_mm(const LensSystem::Surface& surface, double height_mm);

// One glass element: the closed outline of the glass between a surface with glass behind
// it and the next surface, in the meridional (z, y) plane. Both caps are drawn up to their
// own clear semi-aperture; when they differ, the smaller one continues as a flat annulus
// out to the larger one (the element's edge), as lens drawings show a mounted element.
struct ElementOutline {
  int front_surface = -1;  // file index of the scene-side surface
  int rear_surface = -1;   // file index of the film-side surface
  double ior = 1;          // index of the glass
  std::vector<Vec2d> points;  // (z, y) mm, closed polygon (last point joins the first)
};
// Cemented groups give one outline per glass (a doublet is two elements sharing a surface).
std::vector<ElementOutline> compute_element_outlines(const LensSystem& lens);

// Radius (mm) of an axis-centred disk on the rear-vertex plane (z = film distance) that
// contains the crossing of every ray from a film point at film_radius_mm from the axis to a
// point of the rear cap inside its clear aperture. The cap is curved, so that radius exceeds
// the clear semi-aperture a off axis: the ray to the cap point at radius r and axial
// position z(r) crosses the plane z = d at radius at most h |1 - d / z(r)| + r d / z(r).
double rear_aim_radius_mm(const LensSystem& lens, double film_radius_mm);

// A ray traced from the film for drawing.
struct DrawnRay {
  Vec3d film_point;            // where it starts, mm
  std::vector<LensHit> path;   // every surface hit, in trace order
  TraceOutcome outcome;
  LensRay exit;                // the ray leaving the front element (valid when passed)
};
// Meridional fan (the y-z plane): ray_count rays from (0, film_height_mm, 0) aimed at
// evenly spaced points of the rear cap's meridian, spanning its whole clear aperture, so
// that every ray reaches the lens and the picture shows where inside it rays die.
std::vector<DrawnRay> trace_meridional_fan(const LensSystem& lens, double film_height_mm, int ray_count);

struct LensDrawingOptions {
  double film_diagonal_mm = 43.27;  // 36 x 24 mm full frame, as the renderer's default
  // Film heights of the fans as fractions of the half-diagonal.
  std::vector<double> field_fractions{0.0, 0.5, 1.0};
  int rays_per_fan = 11;
  // 3D view: rays from each field point, aimed at a concentric-mapped grid over the rear cap.
  int rays_per_field_3d = 144;
  // Cross-section: when not empty, every fan is traced at each of these wavelengths (nm,
  // LensSystem::at_wavelength) and drawn in that wavelength's colour (issue 9: F, d, C).
  std::vector<double> wavelengths_nm;
  // Ghost paths (issue 26, lens_tools/ghosts.h trace_ghost_fan), drawn in the cross-section
  // beside the film fans (leave field_fractions empty for ghosts alone): polylines in the
  // lens frame from the scene to the film, one colour per fan, its label in the legend.
  struct GhostFan {
    std::string label;
    std::vector<std::vector<Vec3d>> rays;
  };
  std::vector<GhostFan> ghost_fans;
};

// Cross-section to scale: each element as one <path class="element">, the stop as a line
// with a gap of the current stop diameter (class "stop"), the film plane at z = 0 (class
// "film"), the optical axis (class "axis"), one <polyline class="ray"> per traced ray drawn
// up to where it dies, a cross (class "dead-end") at each death, a 10 mm scale bar and a
// legend. Well-formed SVG 1.1.
std::string draw_lens_cross_section_svg(const LensSystem& lens, const LensDrawingOptions& options);

// Oblique orthographic view (30 degrees azimuth, 20 degrees elevation) of the surface rims
// (ellipses, class "rim"), the image circle on the film, and the hit points of rays from
// each field point (class "hit", coloured by field) with crosses where rays die.
std::string draw_lens_hits_3d_svg(const LensSystem& lens, const LensDrawingOptions& options);

}  // namespace lr
