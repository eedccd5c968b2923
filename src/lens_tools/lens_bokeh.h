// The point-spread function of a defocused point (issue 11, `lensrender lens plot --what
// bokeh`): what the iris looks like in the picture, at the centre of the film and at its
// corner, where the barrel clips it (cat's eye). Light is traced from the point to the film,
// so the plot shows the lens's own mapping of the stop (turned, mirrored, distorted).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "core/vec.h"
#include "optics/lens_system.h"

namespace lr {

// One panel: size_px x size_px pixels of pixel_mm on the film, centred on centre_film_mm,
// in the picture's orientation (the camera shows film -x to the right and film -y up, see
// camera.h): row 0 at the top. Each value is the number of rays landing in the pixel, each
// weighted by the iris mask's transmission, per ray traced.
struct PointSpread {
  std::string label;
  Vec3d point_lens_mm;  // the point source
  Vec2d centre_film_mm;
  double pixel_mm = 0;
  int size_px = 0;
  std::vector<double> values;  // row-major
  double passed_fraction = 0;  // of the rays aimed at the front element (see compute_point_spread)
};

// Rays from the point to `rays` uniform points of a disk on the front vertex's plane that
// every ray reaching the front cap inside its rim crosses (trace_from_scene), fixed seed.
PointSpread compute_point_spread(const LensSystem& lens, Vec3d point_lens_mm, Vec2d centre_film_mm, double pixel_mm,
                                 int size_px, int rays, uint64_t seed);

// A point at point_distance_m from the film plane on the axis, and one whose chief ray
// (through the stop's centre) lands at 90% of the half-diagonal toward the picture's
// top-right corner (nothing there when no chief ray gets through). Both panels share the
// pixel size, chosen so that the larger spot fills about 80% of its panel.
std::vector<PointSpread> compute_bokeh_panels(const LensSystem& lens, double film_diagonal_mm, double point_distance_m,
                                              int size_px = 160, int rays = 1000000);

// SVG page with the panels as one image file (png_href, written by the caller with the
// panels side by side, 8 px apart, as the SVG places them), captions and a scale bar.
std::string render_bokeh_svg(const LensSystem& lens, const std::vector<PointSpread>& panels, const std::string& png_href);
// The panels' values, one row per lit pixel: panel, x_mm and y_mm on the film, value.
std::string render_bokeh_csv(const std::vector<PointSpread>& panels);

}  // namespace lr
