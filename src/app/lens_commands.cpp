// `lensrender lens info|focus|list`: first-order data of a lens, focusing, the shipped lenses.
#include "app/lens_commands.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iomanip>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "app/json_text.h"
#include "app/lens_tool_options.h"
#include "core/error.h"
#include "lens_files/coating_file.h"
#include "lens_files/lens_file.h"
#include "lens_files/lens_json.h"
#include "lens_tools/chromatic.h"
#include "lens_tools/ghosts.h"
#include "optics/lens_analysis.h"
#include "optics/lens_system.h"
#include "optics/shipped_data.h"
#include "pupils/exit_pupil.h"

namespace lr {
namespace {

// --- JSON output (strings and numbers from app/json_text.h) ---

class JsonObject {
 public:
  JsonObject& add(const std::string& key, double v) { return raw(key, json_number(v)); }
  JsonObject& add(const std::string& key, int v) { return raw(key, std::to_string(v)); }
  JsonObject& add(const std::string& key, bool v) { return raw(key, v ? "true" : "false"); }
  JsonObject& add(const std::string& key, const std::string& v) { return raw(key, json_string(v)); }
  JsonObject& add(const std::string& key, const char* v) { return raw(key, json_string(v)); }
  JsonObject& raw(const std::string& key, const std::string& json) {
    m_text += (m_text.empty() ? "" : ", ") + json_string(key) + ": " + json;
    return *this;
  }
  std::string str() const { return "{" + m_text + "}"; }

 private:
  std::string m_text;
};

std::string json_array(const std::vector<std::string>& items) {
  std::string out = "[";
  for (size_t i = 0; i < items.size(); ++i) out += (i ? ", " : "") + items[i];
  return out + "]";
}

std::string fixed(double v, int digits = 3) {
  if (!std::isfinite(v)) return v > 0 ? "infinity" : "undefined";
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

// --- shared options ---

struct LensOptions {
  LensToolOptions file;  // LENS, --lens-format, --aperture, --film
  bool json = false;
};

// `lens info` only: the traced field survey (issue 4).
struct InfoOptions {
  LensOptions lens;
  double film_diag_mm = 43.27;  // the renderer's default: 36 x 24 mm full frame
  int field_rays = 100000;      // per sampling mode and field position; 0: no survey
  std::string coating = "none"; // air-glass surfaces the file does not coat, for the ghost table
};

// The ghost table's rows, brightest first (at most kGhostRows).
constexpr size_t kGhostRows = 40;
std::vector<GhostPrediction> ghost_rows(const LensSystem& lens, const std::string& coating) {
  LensSystem coated = lens;
  coated.set_reflections({.max_reflections = 2, .sensor_reflectance = 0, .default_coating = coating_for_option(coating)});
  std::vector<GhostPrediction> ghosts = predict_ghosts(coated, 550);
  std::stable_sort(ghosts.begin(), ghosts.end(),
                   [](const GhostPrediction& a, const GhostPrediction& b) { return a.relative_energy > b.relative_energy; });
  return ghosts;
}

void add_lens_options(CLI::App* cmd, LensOptions* o) {
  add_lens_tool_options(cmd, &o->file);
  cmd->add_flag("--json", o->json, "print one JSON object");
}

// Info and focus also describe a lens without a real infinity focus (a diverging one).
LensSystem open_lens(const LensOptions& o) { return open_lens_for_tool(o.file, InfinityFocus::IfReal); }

// --- lens info ---

// The iris line(s) of `lens info` (issue 11); empty for the plain circular stop.
std::string describe_iris(const LensSystem& lens) {
  const Iris* iris = lens.iris();
  if (!iris) return "";
  std::ostringstream out;
  const IrisShape& s = iris->shape();
  out << "  iris                       ";
  if (s.blades == 0) {
    out << "circular";
  } else {
    out << s.blades << " blades, rotation " << fixed(s.rotation_deg, 2) << " deg (counter-clockwise seen from the film), "
        << "curvature " << fixed(s.curvature, 3);
  }
  out << "\n";
  if (iris->has_blades()) {
    out << "                             corners on a " << fixed(2 * iris->circumradius_mm()) << " mm circle"
        << (iris->circumradius_mm() > iris->housing_radius_mm() ? " (clipped by the fully open stop)" : "") << "; area "
        << fixed(iris->area_mm2()) << " mm^2 = the circle of the equivalent diameter " << fixed(iris->equivalent_diameter_mm())
        << " mm\n";
  } else if (s.blades != 0) {
    out << "                             blades retracted (fully open): the stop is the " << fixed(2 * iris->outer_radius_mm())
        << " mm circle\n";
  }
  if (const TransmissionMask* mask = iris->mask())
    out << "  aperture mask              " << printable_inline(mask->name()) << " (" << mask->width() << " x "
        << mask->height() << "), mean transmission " << fixed(mask->mean_over_disk(), 4)
        << " over the disk it is mapped onto\n";
  return out.str();
}

std::string iris_json(const LensSystem& lens) {
  const Iris* iris = lens.iris();
  if (!iris) return "null";
  JsonObject j;
  j.add("blades", iris->shape().blades)
      .add("rotation_deg", iris->shape().rotation_deg)
      .add("curvature", iris->shape().curvature)
      .add("blades_showing", iris->has_blades())
      .add("equivalent_diameter_mm", iris->equivalent_diameter_mm())
      .add("corner_circle_diameter_mm", 2 * iris->circumradius_mm())
      .add("area_mm2", iris->area_mm2())
      .raw("mask", iris->mask() ? json_string(iris->mask()->name()) : "null")
      .raw("mask_mean_transmission", iris->mask() ? json_number(iris->mask()->mean_over_disk()) : "null");
  return j.str();
}

// Field positions of the survey, as fractions of the film half-diagonal: the centre, half-way
// and the corner (issue 4).
constexpr double kSurveyFields[] = {0.0, 0.5, 1.0};
// Lateral colour at 70% and 100% of the half-diagonal (issue 9).
constexpr double kLateralColorFields[] = {0.7, 1.0};

// How a medium disperses, for the surface table.
std::string glass_description(const Medium& m) {
  switch (m.kind()) {
    case Medium::Kind::Constant: return "-";
    case Medium::Kind::AbbeModel: return "nd/Vd model";
    case Medium::Kind::Catalogue:
      return printable_inline(m.glass_label());
  }
  return "-";
}
std::string optional_json(const std::optional<double>& v) { return v ? json_number(*v) : "null"; }

void print_colour_errors(const LensSystem& lens, const std::optional<AxialColor>& axial_color,
                         const std::vector<LateralColor>& lateral, double focus_m, std::ostream& out) {
  if (!axial_color) {
    out << "\ncolour: none: a diverging lens forms no real image (no object is in focus)\n";
    return;
  }
  const AxialColor& axial = *axial_color;
  out << "\ncolour (F 486.1 nm minus C 656.3 nm, object in focus at the d line: "
      << (std::isfinite(focus_m) ? fixed(focus_m) + " m" : std::string("infinity")) << "):\n";
  if (!lens.is_dispersive()) {
    out << "  none: no glass has dispersion data (no Abbe numbers or glass names in the file)\n";
    return;
  }
  out << "  axial colour               " << fixed(axial.paraxial_mm, 4) << " mm paraxial, " << fixed(axial.real_mm, 4)
      << " mm best focus of real rays at the stop (film distance F - C)\n";
  for (const LateralColor& c : lateral)
    out << "  lateral colour at " << std::setw(3) << int(std::lround(100 * c.field_fraction)) << "%     "
        << (c.f_minus_c_mm ? fixed(1000 * *c.f_minus_c_mm, 2) + " um" : std::string("-")) << " (chief-ray height F - C, film radius "
        << fixed(c.film_radius_mm) << " mm)\n";
}

void check_info_options(const InfoOptions& info) {
  if (!(info.film_diag_mm > 0))
    throw InputError::for_option("--film-diag", "the film diagonal must be a positive number of mm, found " + fixed(info.film_diag_mm));
  if (info.field_rays < 0)
    throw InputError::for_option("--field-rays", "the number of rays must not be negative, found " + std::to_string(info.field_rays));
}

// `lens info` of `dispersive`, opened with info.lens.
void write_lens_info(const LensSystem& dispersive, const InfoOptions& info, std::ostream& out) {
  const LensOptions& o = info.lens;
  // Everything but the colour errors at --wavelength (the d line by default).
  const LensSystem lens = dispersive.at_wavelength(o.file.wavelength_nm);
  // Relative illumination and survival by tracing, at the film distance shown (given, or
  // infinity focus) and the requested stop.
  const double half_diagonal_mm = 0.5 * info.film_diag_mm;
  const double infinity_mm = infinity_focus_film_distance(lens);
  const bool film_given = o.file.film_mm > 0;
  std::optional<FieldSurvey> survey;
  std::string no_survey_reason;
  if (info.field_rays > 0 && !film_given && !(infinity_mm > 0))
    no_survey_reason = "the lens forms no real image of a distant object (film for infinity focus " + fixed(infinity_mm) +
                       " mm); give --film for a survey";
  else if (info.field_rays > 0) {
    check_tool_film_clears_rear(o.file, lens);
    survey = compute_field_survey(lens, half_diagonal_mm, kSurveyFields, info.field_rays);
  }
  const LensPrescription& rx = lens.prescription();
  const ParaxialProperties p = compute_paraxial_properties(lens);
  // A diverging lens has no focus distance for any film distance.
  double focus_m = film_given ? NAN : INFINITY;
  if (film_given && p.efl_mm > 0) focus_m = focus_distance_for_film(lens, o.file.film_mm);
  const auto surfaces = lens.surfaces();
  const auto media = dispersive.media();
  // Colour errors for the object in focus at the d line (film as shown). A diverging lens
  // (EFL <= 0) forms no real image, so there is no object in focus and no colour error.
  const bool real_image = p.efl_mm > 0;
  const double d_focus_m =
      real_image ? focus_distance_for_film(dispersive.at_wavelength(kWavelengthD_nm), lens.film_distance_mm()) : NAN;
  const std::optional<AxialColor> axial =
      real_image ? std::optional(compute_axial_color(dispersive, d_focus_m)) : std::nullopt;
  const std::vector<LateralColor> lateral =
      real_image && dispersive.is_dispersive()
          ? compute_lateral_color(dispersive, half_diagonal_mm, kLateralColorFields, d_focus_m)
          : std::vector<LateralColor>{};
  auto lateral_at = [&](size_t i) -> std::optional<double> {
    if (!real_image) return std::nullopt;
    if (!dispersive.is_dispersive()) return 0.0;
    return lateral[i].f_minus_c_mm;
  };

  if (o.json) {
    std::vector<std::string> rows;
    for (size_t i = 0; i < rx.surfaces.size(); ++i) {
      const LensSurfaceSpec& s = rx.surfaces[i];
      JsonObject row;
      row.add("index", int(i))
          .add("line", s.source_line)
          .add("radius_mm", s.radius_mm)
          .add("thickness_mm", s.thickness_mm)
          .add("ior", surfaces[i].ior_behind)
          .add("aperture_diameter_mm", 2 * surfaces[i].aperture_radius_mm)
          .raw("abbe_number", s.abbe_number ? json_number(*s.abbe_number) : "null")
          .add("nd", dispersive.surfaces()[i].ior_behind)
          .raw("vd", optional_json(media[size_t(surfaces[i].medium_behind)].abbe_number()))
          .raw("glass", media[size_t(surfaces[i].medium_behind)].kind() == Medium::Kind::Catalogue
                            ? json_string(media[size_t(surfaces[i].medium_behind)].glass_label())
                            : "null")
          .add("conic", s.conic)
          .raw("asphere_coefficients", json_array([&] {
            std::vector<std::string> a;
            for (double c : s.asphere_coefficients) a.push_back(json_number(c));
            return a;
          }()))
          .add("is_stop", s.is_stop)
          .add("vertex_z_mm", surfaces[i].vertex_z_mm);
      rows.push_back(row.str());
    }
    JsonObject j;
    j.add("name", rx.name)
        .add("path", rx.path)
        .add("format", lens_file_format_name(rx.format))
        .raw("nominal_focal_length_mm", rx.nominal_focal_length_mm ? json_number(*rx.nominal_focal_length_mm) : "null")
        .add("efl_mm", p.efl_mm)
        .add("bfd_mm", p.bfd_mm)
        .add("ffd_mm", p.ffd_mm)
        .add("front_principal_plane_mm", p.front_principal_plane_mm)
        .add("rear_principal_plane_mm", p.rear_principal_plane_mm)
        .add("entrance_pupil_position_mm", p.entrance_pupil_position_mm)
        .add("entrance_pupil_diameter_mm", p.entrance_pupil_diameter_mm)
        .add("exit_pupil_position_mm", p.exit_pupil_position_mm)
        .add("exit_pupil_diameter_mm", p.exit_pupil_diameter_mm)
        .add("stop_diameter_mm", lens.stop_diameter_mm())
        .add("max_stop_diameter_mm", lens.max_stop_diameter_mm())
        .add("stop_surface", lens.stop_index())
        .raw("iris", iris_json(lens))
        .add("limiting_surface", p.limiting_surface)
        .add("f_number", p.f_number)
        .add("f_number_open", p.f_number_open)
        .add("total_track_mm", p.total_track_mm)
        .add("infinity_film_mm", infinity_mm)
        .add("image_distance_in_file_mm", rx.surfaces.back().thickness_mm)
        .add("film_mm", lens.film_distance_mm())
        .add("focus_distance_m", focus_m)
        .add("wavelength_nm", o.file.wavelength_nm)
        .add("dispersive", dispersive.is_dispersive())
        .raw("axial_color_mm", optional_json(axial ? std::optional(axial->paraxial_mm) : std::nullopt))
        .raw("axial_color_real_mm", optional_json(axial ? std::optional(axial->real_mm) : std::nullopt))
        .raw("lateral_color_mm", JsonObject()
                                     .raw("field_70", optional_json(lateral_at(0)))
                                     .raw("field_100", optional_json(lateral_at(1)))
                                     .str())
        .raw("surfaces", json_array(rows));
    std::vector<std::string> ghost_json;
    for (const GhostPrediction& g : ghost_rows(lens, info.coating))
      ghost_json.push_back(JsonObject()
                               .raw("surfaces", json_array({std::to_string(g.first), std::to_string(g.second)}))
                               .add("film_radius_mm", g.film_radius_mm)
                               .add("magnification", g.magnification)
                               .raw("focus_z_mm", optional_json(g.focus_z_mm))
                               .add("entrance_radius_mm", g.entrance_radius_mm)
                               .add("reflectance_first", g.reflectance_i)
                               .add("reflectance_second", g.reflectance_j)
                               .add("relative_energy", g.relative_energy)
                               .str());
    j.add("ghost_coating", info.coating).raw("ghosts", json_array(ghost_json));
    if (survey) {
      std::vector<std::string> points;
      for (const FieldSurveyPoint& s : survey->points) {
        JsonObject point;
        point.add("field_fraction", s.field_fraction)
            .add("film_radius_mm", s.film_radius_mm)
            .add("irradiance_sr", s.irradiance_sr)
            .add("irradiance_std_error_sr", s.irradiance_std_error_sr)
            .add("relative_illumination", s.relative_illumination)
            .add("survival_rear", s.survival_rear)
            .add("survival_pupil", s.survival_pupil);
        points.push_back(point.str());
      }
      j.add("film_diagonal_mm", info.film_diag_mm)
          .add("field_rays", info.field_rays)
          .add("pupil_build_s", survey->pupil_build_seconds)
          .raw("field_survey", json_array(points));
    }
    out << j.str() << "\n";
    return;
  }

  out << "lens " << printable_inline(rx.name) << " (" << printable_inline(rx.path) << ", "
      << lens_file_format_name(rx.format) << " format";
  if (rx.nominal_focal_length_mm) out << ", nominal focal length " << fixed(*rx.nominal_focal_length_mm) << " mm";
  out << ")\n";
  for (const std::string& c : rx.comments) {
    const auto first = c.find_first_not_of(" \t");
    if (first != std::string::npos) out << "  #" << printable_inline(c) << "\n";
  }
  out << "\nsurfaces, front (scene side) to back (film side); z from the film at film " << fixed(lens.film_distance_mm())
      << " mm";
  if (o.file.wavelength_nm != kWavelengthD_nm) out << "; index at " << fixed(o.file.wavelength_nm, 1) << " nm";
  out << ":\n";
  char buf[320];
  std::snprintf(buf, sizeof buf, "  %3s %5s %12s %12s %8s %12s %7s %10s  %s\n", "#", "line", "radius_mm", "thickness_mm",
                "index", "aperture_mm", "Vd", "z_mm", "glass");
  out << buf;
  for (size_t i = 0; i < rx.surfaces.size(); ++i) {
    const LensSurfaceSpec& s = rx.surfaces[i];
    const Medium& m = media[size_t(surfaces[i].medium_behind)];
    const auto vd = m.abbe_number();
    std::snprintf(buf, sizeof buf, "  %3zu %5d %12.4f %12.4f %8.4f %12.4f %7s %10.4f  %s%s\n", i, s.source_line,
                  s.radius_mm, s.thickness_mm, surfaces[i].ior_behind, 2 * surfaces[i].aperture_radius_mm,
                  vd ? fixed(*vd, 2).c_str() : "-", surfaces[i].vertex_z_mm, glass_description(m).c_str(),
                  s.is_stop ? (s.radius_mm == 0 ? "  stop" : "  stop (iris at this surface)") : "");
    out << buf;
    if (surfaces[i].shape.kind == SurfaceKind::Conic || surfaces[i].shape.kind == SurfaceKind::EvenAsphere) {
      out << "        " << (surfaces[i].shape.kind == SurfaceKind::Conic ? "conic" : "even asphere") << ": k "
          << s.conic;
      for (size_t k = 0; k < s.asphere_coefficients.size(); ++k)
        if (s.asphere_coefficients[k] != 0) out << ", A" << 2 * (k + 1) << " " << s.asphere_coefficients[k];
      out << "\n";
    }
  }
  if (rx.surfaces.back().thickness_mm != 0)
    out << "  (the last thickness, " << fixed(rx.surfaces.back().thickness_mm)
        << " mm, is the file's image distance; it is not part of the lens)\n";
  out << "\nparaxial (y-nu) data";
  if (o.file.wavelength_nm != kWavelengthD_nm) out << " at " << fixed(o.file.wavelength_nm, 1) << " nm";
  out << ":\n";
  out << "  effective focal length     " << fixed(p.efl_mm) << " mm\n";
  out << "  back focal distance        " << fixed(p.bfd_mm) << " mm (rear vertex to rear focal point)\n";
  out << "  front focal distance       " << fixed(p.ffd_mm) << " mm (front focal point to front vertex)\n";
  out << "  principal plane H          " << fixed(p.front_principal_plane_mm) << " mm from the front vertex (+ toward the film)\n";
  out << "  principal plane H'         " << fixed(p.rear_principal_plane_mm) << " mm from the rear vertex (+ toward the film)\n";
  out << "  entrance pupil             diameter " << fixed(p.entrance_pupil_diameter_mm) << " mm, "
      << fixed(p.entrance_pupil_position_mm) << " mm from the front vertex (+ toward the film)\n";
  out << "  exit pupil                 diameter " << fixed(p.exit_pupil_diameter_mm) << " mm, "
      << fixed(p.exit_pupil_position_mm) << " mm from the rear vertex (+ toward the film)\n";
  out << "  aperture stop              " << fixed(lens.stop_diameter_mm()) << " mm (fully open " << fixed(lens.max_stop_diameter_mm())
      << " mm), surface " << lens.stop_index() << "\n";
  out << describe_iris(lens);
  out << "  f-number                   f/" << fixed(p.f_number, 2) << " (fully open f/" << fixed(p.f_number_open, 2) << ")\n";
  if (p.limiting_surface != lens.stop_index())
    out << "  note: surface " << p.limiting_surface << " (line " << rx.surfaces[p.limiting_surface].source_line
        << ") clips the paraxial axial beam before the stop does\n";
  out << "  total track                " << fixed(p.total_track_mm) << " mm (front vertex to rear vertex)\n";
  out << "  film for infinity focus    " << fixed(infinity_mm) << " mm (thick lens from near-axis real rays)\n";
  if (o.file.film_mm > 0)
    out << "  at film " << fixed(o.file.film_mm) << " mm the lens focuses at " << fixed(focus_m) << " m from the film\n";
  print_colour_errors(dispersive, axial, lateral, d_focus_m, out);
  const std::vector<GhostPrediction> ghosts = ghost_rows(lens, info.coating);
  out << "\nghosts (paraxial, on-axis point at infinity, 550 nm, coating " << info.coating << " on uncoated air-glass "
      << "surfaces; reflected at j, then i):\n";
  std::snprintf(buf, sizeof buf, "  %4s %4s %12s %12s %12s %9s %9s %12s\n", "i", "j", "radius_mm", "focus_z_mm",
                "beam_mm", "R_i", "R_j", "rel_energy");
  out << buf;
  for (size_t k = 0; k < std::min(ghosts.size(), kGhostRows); ++k) {
    const GhostPrediction& g = ghosts[k];
    std::snprintf(buf, sizeof buf, "  %4d %4d %12.4f %12s %12.4f %8.3f%% %8.3f%% %12.3e\n", g.first, g.second,
                  g.film_radius_mm, g.focus_z_mm ? fixed(*g.focus_z_mm, 3).c_str() : "-", g.entrance_radius_mm,
                  100 * g.reflectance_i, 100 * g.reflectance_j, g.relative_energy);
    out << buf;
  }
  if (ghosts.size() > kGhostRows) out << "  (" << ghosts.size() - kGhostRows << " fainter ghosts not shown; --json lists all)\n";
  out << "  radius: the ghost disk on the film; focus_z: where it focuses (film at 0, + toward the lens); beam:\n"
      << "  entrance radius that passes its path; rel_energy: ghost / direct image (R_i R_j, transmittances, beam areas)\n";
  if (!no_survey_reason.empty()) out << "\nno field survey: " << no_survey_reason << "\n";
  if (!survey) return;
  out << "\nfield survey by tracing, film " << fixed(lens.film_distance_mm()) << " mm, stop " << fixed(lens.stop_diameter_mm())
      << " mm, film diagonal " << fixed(info.film_diag_mm) << " mm; " << info.field_rays << " rays per mode and point:\n";
  char row[160];
  std::snprintf(row, sizeof row, "  %7s %10s %13s %14s %14s\n", "field", "radius_mm", "rel. illum.", "survival rear",
                "survival pupil");
  out << row;
  for (const FieldSurveyPoint& s : survey->points) {
    std::snprintf(row, sizeof row, "  %6.0f%% %10.3f %13.4f %13.1f%% %13.1f%%\n", 100 * s.field_fraction, s.film_radius_mm,
                  s.relative_illumination, 100 * s.survival_rear, 100 * s.survival_pupil);
    out << row;
  }
  out << "  relative illumination: film irradiance / irradiance at the centre (vignetting and cos^4 together);\n"
      << "  survival: fraction of camera rays that leave the front element, rear-element vs exit-pupil sampling\n"
      << "  exit-pupil tables built in " << fixed(survey->pupil_build_seconds) << " s\n";
}

void run_lens_info(const InfoOptions& info, std::ostream& out) {
  check_info_options(info);
  write_lens_info(open_lens(info.lens), info, out);
}

// --- lens focus ---

struct FocusOptions {
  LensOptions lens;
  double distance_m = 0;
  double film_mm = 0;
  bool best = false;
};

void run_lens_focus(const FocusOptions& f, std::ostream& out) {
  LensOptions o = f.lens;
  if (f.film_mm != 0) {
    o.file.film_mm = f.film_mm;
    const LensSystem lens = open_lens(o).at_wavelength(o.file.wavelength_nm);
    const double focus_m = focus_distance_for_film(lens, f.film_mm);
    if (o.json) {
      JsonObject j;
      j.add("name", lens.prescription().name)
          .add("film_mm", f.film_mm)
          .add("focus_distance_m", focus_m)
          .add("at_infinity", !std::isfinite(focus_m))
          .add("infinity_film_mm", infinity_focus_film_distance(lens));
      out << j.str() << "\n";
    } else if (std::isfinite(focus_m)) {
      out << "film " << fixed(f.film_mm) << " mm focuses " << printable_inline(lens.prescription().name) << " at "
          << fixed(focus_m, 4) << " m from the film (thick lens from near-axis real rays)\n";
    } else {
      out << "film " << fixed(f.film_mm) << " mm is at or inside the infinity focus of "
          << printable_inline(lens.prescription().name) << " (" << fixed(infinity_focus_film_distance(lens))
          << " mm): focused at infinity\n";
    }
    return;
  }
  if (!(f.distance_m > 0))
    throw InputError::for_option("--distance", "the focus distance must be a positive number of metres, found " +
                                                   fixed(f.distance_m));
  LensSystem lens = open_lens(o).at_wavelength(o.file.wavelength_nm);
  double film_mm = 0;
  try {
    film_mm = film_distance_for_focus(lens, f.distance_m);
  } catch (const InputError& e) {
    // The distance's own errors name --focus there; those of the lens name its file.
    if (e.location().path != "--focus") throw;
    throw InputError::for_option("--distance", e.message());
  }
  const ParaxialProperties p = compute_paraxial_properties(lens);
  const double paraxial_mm = paraxial_film_distance_for_focus(p, f.distance_m);
  const double best_mm = f.best ? best_focus_film_distance(lens, f.distance_m) : NAN;
  if (o.json) {
    JsonObject j;
    j.add("name", lens.prescription().name)
        .add("focus_distance_m", f.distance_m)
        .add("film_mm", f.best ? best_mm : film_mm)
        .add("thick_lens_film_mm", film_mm)
        .add("paraxial_film_mm", paraxial_mm)
        .add("f_number", p.f_number);
    if (f.best) j.add("best_film_mm", best_mm).add("best_minus_thick_lens_mm", best_mm - film_mm);
    out << j.str() << "\n";
    return;
  }
  char distance[64];
  std::snprintf(distance, sizeof distance, f.distance_m < 1e6 ? "%.4f" : "%.6g", f.distance_m);
  out << (std::isfinite(f.distance_m) ? "focus at " + std::string(distance) + " m from the film" : std::string("focus at infinity"))
      << ": film " << fixed(film_mm) << " mm"
      << " (thick lens from near-axis real rays; paraxial " << fixed(paraxial_mm) << " mm)\n";
  if (f.best)
    out << "smallest RMS spot at f/" << fixed(p.f_number, 2) << ": film " << fixed(best_mm) << " mm ("
        << (best_mm >= film_mm ? "+" : "") << fixed(best_mm - film_mm) << " mm from the thick-lens focus: spherical aberration)\n";
}

// --- lens list ---

struct ShippedLens {
  std::string name;  // relative to the lens folder, without ".dat" (".zmx", ".json")
  std::string path;
};

std::vector<ShippedLens> find_shipped_lenses() {
  namespace fs = std::filesystem;
  const fs::path dir = shipped_lens_directory();
  std::vector<ShippedLens> found;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string ext = it->path().extension().string();
    if (!it->is_regular_file(ec) || (ext != ".dat" && ext != ".zmx" && ext != ".json")) continue;
    std::string rel = fs::relative(it->path(), dir, ec).generic_string();
    rel.resize(rel.size() - ext.size());
    found.push_back({rel, it->path().string()});
  }
  // Top level first, then the subfolders; alphabetical within each.
  std::sort(found.begin(), found.end(), [](const ShippedLens& a, const ShippedLens& b) {
    const bool a_top = a.name.find('/') == std::string::npos, b_top = b.name.find('/') == std::string::npos;
    return a_top != b_top ? a_top : a.name < b.name;
  });
  return found;
}

void run_lens_list(bool json, std::ostream& out) {
  const std::vector<ShippedLens> lenses = find_shipped_lenses();
  std::vector<std::string> rows;
  if (!json) out << "shipped lenses in " << printable_inline(shipped_lens_directory()) << ":\n";
  for (const ShippedLens& l : lenses) {
    try {
      LensSystem lens(load_lens_file(l.path), 1.0);
      const ParaxialProperties p = compute_paraxial_properties(lens);
      if (json) {
        JsonObject j;
        j.add("name", l.name).add("path", l.path).add("efl_mm", p.efl_mm).add("f_number_open", p.f_number_open);
        rows.push_back(j.str());
      } else {
        char buf[256];
        std::snprintf(buf, sizeof buf, "  %-40s EFL %8.3f mm  f/%.2f\n", printable_inline(l.name).c_str(), p.efl_mm,
                      p.f_number_open);
        out << buf;
      }
    } catch (const InputError& e) {
      if (json) {
        JsonObject j;
        j.add("name", l.name).add("path", l.path).add("error", e.what());
        rows.push_back(j.str());
      } else {
        out << "  " << printable_inline(l.name) << ": " << printable_inline(e.what()) << "\n";
      }
    }
  }
  if (json) out << JsonObject().add("lens_directory", shipped_lens_directory()).raw("lenses", json_array(rows)).str() << "\n";
}

// --- lens convert ---

struct ConvertOptions {
  LensToolOptions file;  // LENS, --lens-format, --verbose
  std::string output;
};

// The prescription as lensrender's JSON (lenses/FORMAT.md "JSON"), after the same checks as
// every other use of the lens (so a converted file always loads).
void run_lens_convert(const ConvertOptions& o) {
  namespace fs = std::filesystem;
  if (fs::path(o.output).extension() != ".json")
    throw InputError::for_option("--output", "the output must be a .json file, found '" + o.output + "'");
  check_tool_output(o.file, o.output, "--output");
  LensPrescription prescription = load_lens_file(resolve_lens_path(o.file.lens), lens_file_format_from_name(o.file.format));
  for (const std::string& w : prescription.warnings) std::fprintf(stderr, "warning: %s\n", printable_message(w).c_str());
  if (o.file.verbose) print_skipped_keywords(prescription, std::cerr);
  const LensSystem lens(prescription, 1.0);  // the tracer's checks too
  write_tool_output(o.output, write_lens_json(prescription), "--output");
}

// Prints what a tool wrote to `out`. Text echoes the lens file (its name, comments, glass
// names), whose bytes must not act on the terminal (an ESC ]0; in a comment retitled it):
// printable_text shows control bytes as \xNN (issue 25). JSON already escapes them
// (json_string) and must stay valid JSON.
void print_tool_text(bool json, const std::function<void(std::ostream&)>& run) {
  std::ostringstream text;
  run(text);
  std::cout << (json ? text.str() : printable_text(text.str())) << std::flush;
}

}  // namespace

std::string lens_info_json(const LensSystem& lens, const LensToolOptions& options, double film_diag_mm, int field_rays) {
  const InfoOptions info{.lens = {.file = options, .json = true}, .film_diag_mm = film_diag_mm, .field_rays = field_rays};
  check_info_options(info);
  std::ostringstream out;
  write_lens_info(lens, info, out);
  return out.str();
}

CLI::App* add_lens_commands(CLI::App& app) {
  CLI::App* lens = app.add_subcommand("lens", "lens tools: info, focus, list, convert");
  lens->require_subcommand(1);

  auto info = std::make_shared<InfoOptions>();
  CLI::App* info_cmd = lens->add_subcommand(
      "info", "surface table, focal lengths, principal planes, pupils, f-number; vignetting and ray survival by tracing");
  add_lens_options(info_cmd, &info->lens);
  add_wavelength_option(info_cmd, &info->lens.file);
  info_cmd->add_option("--film", info->lens.file.film_mm, "film distance (rear vertex to film), mm; default: a .zmx's image surface, else infinity focus");
  info_cmd->add_option("--film-diag", info->film_diag_mm, "film diagonal for the field survey, mm")->capture_default_str();
  info_cmd->add_option("--field-rays", info->field_rays,
                       "rays per sampling mode and field position (centre, 50%, 100% of the half-diagonal); 0: no survey")
      ->capture_default_str();
  info_cmd->add_option("--coating", info->coating,
                       "coating of the air-glass surfaces the file does not coat, for the ghost table: none, single, "
                       "multi or a coating file")
      ->capture_default_str();
  info_cmd->callback([info] { print_tool_text(info->lens.json, [&](std::ostream& out) { run_lens_info(*info, out); }); });

  auto focus = std::make_shared<FocusOptions>();
  CLI::App* focus_cmd = lens->add_subcommand("focus", "film distance for a focus distance, or the reverse");
  add_lens_options(focus_cmd, &focus->lens);
  add_wavelength_option(focus_cmd, &focus->lens.file);
  CLI::Option* distance =
      focus_cmd->add_option("--distance", focus->distance_m, "focus distance from the film plane, m (inf: infinity)");
  CLI::Option* film = focus_cmd->add_option("--film", focus->film_mm, "film distance (rear vertex to film), mm: prints the focus distance");
  distance->excludes(film);
  CLI::Option* best = focus_cmd->add_flag("--best", focus->best, "also find the film distance of the smallest RMS spot at the stop");
  best->excludes(film);
  focus_cmd->callback([focus, distance, film] {
    if (distance->count() == 0 && film->count() == 0)
      throw InputError::for_option("--distance", "give --distance M (focus distance) or --film MM (film distance)");
    print_tool_text(focus->lens.json, [&](std::ostream& out) { run_lens_focus(*focus, out); });
  });

  auto list_json = std::make_shared<bool>(false);
  CLI::App* list_cmd = lens->add_subcommand("list", "the shipped lenses with focal length and f-number");
  list_cmd->add_flag("--json", *list_json, "print one JSON object");
  list_cmd->callback([list_json] { print_tool_text(*list_json, [&](std::ostream& out) { run_lens_list(*list_json, out); }); });

  auto convert = std::make_shared<ConvertOptions>();
  CLI::App* convert_cmd =
      lens->add_subcommand("convert", "write a lens in any supported format as lensrender's JSON lens file (lossless)");
  add_lens_file_options(convert_cmd, &convert->file);
  convert_cmd->add_option("-o,--output", convert->output, "output .json file")->required();
  convert_cmd->callback([convert] { run_lens_convert(*convert); });
  return lens;
}

}  // namespace lr
