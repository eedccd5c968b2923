#include "app/render_plan.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <numbers>

#include "app/aperture_mask.h"
#include "app/lens_scaling.h"
#include "app/option_values.h"
#include "app/partial_render_file.h"
#include "lens_files/coating_file.h"
#include "core/error.h"
#include "io/image_io.h"
#include "pupils/exit_pupil.h"

namespace lr {
namespace fs = std::filesystem;

namespace {

// The options that render a series when given a list or start:stop:count. Each given option
// is one axis of the grid, the first row outermost; its value at a grid point takes effect
// in configure_image.
struct SeriesOption {
  const char* option;    // "--film"
  const char* name_tag;  // in file names: "_film36.36"
  std::optional<std::string> RenderOptions::*text;
  SweepValueCheck check = check_sweep_value_positive;
};
void check_blade_count(const std::string& option, double value) {
  if (value != std::floor(value)) throw InputError::for_option(option, "the number of blades must be a whole number, got " + format_significant(value));
  // Beyond an int the count cannot reach validate_iris_shape as given (a clamped count
  // would be what its message reports).
  if (value < std::numeric_limits<int>::min())
    throw InputError::for_option(option, "an iris needs at least 3 blades (0 for the circular stop), found " + format_significant(value));
  if (value > std::numeric_limits<int>::max())
    throw InputError::for_option(option, "far too many blades (found " + format_significant(value) +
                                             "); beyond a few dozen the opening is a circle: use 0");
  validate_iris_shape({.blades = int(value)});
}
void check_any_finite(const std::string&, double) {}  // parse_sweep_spec rejects non-finite values
void check_blade_curvature(const std::string&, double value) { validate_iris_shape({.blades = 3, .curvature = value}); }

const SeriesOption kSeriesOptions[] = {
    {"--film", "film", &RenderOptions::film_mm},
    {"--focus", "focus", &RenderOptions::focus_m, check_sweep_value_distance},  // inf: infinity focus
    {"--aperture", "ap", &RenderOptions::aperture_mm},
    {"--fstop", "f", &RenderOptions::f_number},
    {"--blades", "blades", &RenderOptions::blades, check_blade_count},
    {"--blade-rotation", "rot", &RenderOptions::blade_rotation_deg, check_any_finite},
    {"--blade-curvature", "curv", &RenderOptions::blade_curvature, check_blade_curvature},
};

// CLI11 enforces these on one command line; a config file and the `render` subcommand can
// still combine them.
void check_exclusive_options(const RenderOptions& o) {
  if (o.film_mm && o.focus_m) throw InputError::for_option("--film", "excludes --focus");
  if (o.aperture_mm && o.f_number) throw InputError::for_option("--aperture", "excludes --fstop");
  if (o.focus_on && (o.film_mm || o.focus_m)) throw InputError::for_option("--focus-on", "excludes --film and --focus");
  if ((o.blade_rotation_deg || o.blade_curvature) && !o.blades)
    throw InputError::for_option(o.blade_rotation_deg ? "--blade-rotation" : "--blade-curvature", "needs --blades");
}

// The iris options that are not series axes: the mask, loaded once for every image.
void plan_iris(RenderPlan& plan) {
  const RenderOptions& o = plan.options;
  plan.iris = o.blades || !o.aperture_mask.empty();
  if (!o.aperture_mask.empty()) plan.aperture_mask = load_aperture_mask(o.aperture_mask);
}

std::vector<SweepAxis> parse_series_axes(const RenderOptions& o) {
  std::vector<SweepAxis> axes;
  for (const SeriesOption& s : kSeriesOptions)
    if (const std::optional<std::string>& text = o.*s.text)
      axes.push_back({s.option, s.name_tag, parse_sweep_spec(s.option, *text, s.check)});
  return axes;
}

std::optional<Vec2d> parse_focus_pixel(const RenderOptions& o, int width, int height) {
  if (!o.focus_on) return std::nullopt;
  const auto v = parse_numbers("--focus-on", *o.focus_on, 2, "a pixel X,Y");
  if (v[0] < 0 || v[1] < 0 || v[0] >= width || v[1] >= height)
    throw InputError::for_option("--focus-on", "pixel " + *o.focus_on + " is outside the " + o.resolution + " image");
  return Vec2d{v[0], v[1]};
}

EnvironmentChoice parse_environment(const std::string& env) {
  EnvironmentChoice choice;
  if (env.empty()) return choice;
  const auto parts = split(env, ',');
  std::vector<double> values;
  for (const auto& p : parts)
    if (const auto v = to_double(p)) values.push_back(*v);
  if (values.size() == parts.size() && (values.size() == 1 || values.size() == 3)) {
    for (const double v : values)
      if (v < 0) throw InputError::for_option("--env", "radiance must not be negative, got " + quote_input(env));
    choice.constant = values.size() == 1 ? Rgb{float(values[0]), float(values[0]), float(values[0])}
                                         : Rgb{float(values[0]), float(values[1]), float(values[2])};
  } else if (!values.empty() || env.find(',') != std::string::npos) {
    throw InputError::for_option("--env", "expected r,g,b, a single number or an image path, got " + quote_input(env));
  } else {
    choice.path = env;
    if (const std::string problem = input_file_problem(choice.path); !problem.empty())
      throw InputError::for_option("--env", problem + " " + quote_input(choice.path, 200));
  }
  return choice;
}

std::optional<ShardChoice> parse_shard(const RenderOptions& o) {
  if (o.shard.empty()) return std::nullopt;
  const auto slash = o.shard.find('/');
  ShardChoice s;
  bool ok = slash != std::string::npos;
  if (ok) {
    const char* text = o.shard.data();
    const auto [p1, e1] = std::from_chars(text, text + slash, s.index);
    const auto [p2, e2] = std::from_chars(text + slash + 1, text + o.shard.size(), s.count);
    ok = e1 == std::errc() && p1 == text + slash && e2 == std::errc() && p2 == text + o.shard.size();
  }
  if (!ok) throw InputError::for_option("--shard", "expected K/N (shard K of N, e.g. 3/8), got '" + o.shard + "'");
  if (s.count < 1 || s.index < 1 || s.index > s.count)
    throw InputError::for_option("--shard", "K must be 1 to N, got '" + o.shard + "'");
  if (s.count > o.spp)
    throw InputError::for_option("--shard", "more shards (" + std::to_string(s.count) + ") than samples per pixel (--spp " +
                                                std::to_string(o.spp) + ")");
  return s;
}

// Keeps only the --image of the series (all of them without it).
std::vector<SweepPoint> select_images(const RenderOptions& o, const std::vector<SweepPoint>& points,
                                      std::vector<int>& indices) {
  indices.clear();
  if (o.image > int(points.size()))
    throw InputError::for_option("--image", "the series has " + std::to_string(points.size()) + " image" +
                                                (points.size() == 1 ? "" : "s") + ", got " + std::to_string(o.image));
  std::vector<SweepPoint> kept;
  for (size_t i = 0; i < points.size(); ++i)
    if (o.image == 0 || int(i) + 1 == o.image) {
      kept.push_back(points[i]);
      indices.push_back(int(i));
    }
  return kept;
}

void check_scene_file(const std::string& scene) {
  std::error_code ec;
  if (!fs::exists(scene, ec)) throw InputError(FileLoc{scene}, "no such file");
  if (!fs::is_regular_file(scene, ec)) throw InputError(FileLoc{scene}, "not a regular file");
}

// The lens file, and the lens fully open at its back focal distance: the start of every
// image's lens and the reference for the run's exposure.
void load_lens(RenderPlan& plan) {
  const RenderOptions& o = plan.options;
  plan.lens_path = resolve_lens_path(o.lens);
  plan.prescription = load_lens_file(plan.lens_path, lens_file_format_from_name(o.lens_format));
  for (const std::string& w : plan.prescription.warnings) std::fprintf(stderr, "warning: %s\n", printable_message(w).c_str());
  if (o.efl_mm > 0 && o.lens_scale != 1)
    throw InputError::for_option("--efl", "give either --efl or --lens-scale, not both");
  if (o.efl_mm > 0) plan.prescription = scale_prescription(plan.prescription, scale_for_efl(plan.prescription, o.efl_mm));
  else if (o.lens_scale != 1) plan.prescription = scale_prescription(plan.prescription, o.lens_scale);
  auto open = std::make_shared<LensSystem>(plan.prescription, 1.0);
  if (o.dispersion == "on" && !open->is_dispersive())
    throw InputError::for_option("--dispersion", plan.prescription.name +
                                                     " has no dispersion data (no Abbe numbers or glass names): "
                                                     "every glass has one index at all wavelengths");
  if (o.dispersion == "off") *open = open->at_wavelength(kWavelengthD_nm);
  if (o.lens_reflections > 0 || o.sensor_reflectance > 0 || o.coating != "none") {
    if (o.lens_reflections == 0)
      throw InputError::for_option(o.sensor_reflectance > 0 ? "--sensor-reflectance" : "--coating",
                                   "matters only with --lens-reflections N > 0");
    open->set_reflections({.max_reflections = o.lens_reflections,
                           .sensor_reflectance = o.sensor_reflectance,
                           .default_coating = coating_for_option(o.coating)});
  }
  const double bfd = compute_paraxial_properties(*open).bfd_mm;
  if (bfd > 0) open->set_film_distance_mm(bfd);
  plan.open_paraxial = compute_paraxial_properties(*open);
  plan.open_lens = std::move(open);
}

// One image per grid point with its output names (final images, or the shard) and its
// partial render file; then every output checked against the inputs, against each other
// and for writability.
void plan_outputs(RenderPlan& plan, const std::vector<SweepPoint>& points, const std::vector<int>& indices,
                  ImageFiles image_files) {
  const bool images_written = image_files == ImageFiles::Written;
  const RenderOptions& o = plan.options;
  plan.output = o.output.empty() ? "out/" + fs::path(o.scene).stem().string() : o.output;
  plan.images.resize(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    PlannedImage& image = plan.images[i];
    image.index = indices[i];
    image.point = points[i];
    const std::string& suffix = points[i].file_suffix;
    if (plan.shard) {
      image.range = shard_range(plan.shard->index, plan.shard->count, o.spp);
      image.part_path = shard_path(plan.output, suffix, plan.shard->index, plan.shard->count);
      plan.outputs.push_back({"--shard", image.part_path});
    } else {
      image.range = {0, uint32_t(o.spp)};
      if (images_written) image.outputs = output_paths_for(plan.output, suffix);
      for (const auto& p : image.outputs) plan.outputs.push_back({"--output", p});
      if (o.checkpoint_s > 0 || o.resume) {
        image.part_path = checkpoint_path(plan.output, suffix);
        plan.outputs.push_back({"--checkpoint", image.part_path});
      }
    }
  }
  if (plan.series() && o.contact_sheet && !plan.shard && o.image == 0 && images_written) {
    plan.sheet_path = output_base(plan.output) + "_sheet.png";
    plan.outputs.push_back({"--output", plan.sheet_path});
  }
  if (plan.settings.aovs.ids && !plan.shard && images_written) {
    plan.ids_path = output_base(plan.output) + ".ids.json";
    plan.outputs.push_back({"--aov", plan.ids_path});
  }
  if (plan.settings.aovs.any() && images_written)
    for (const PlannedImage& image : plan.images)
      if (!plan.shard && std::none_of(image.outputs.begin(), image.outputs.end(), [](const std::string& p) {
            return fs::path(p).extension() == ".exr";
          }))
        throw InputError::for_option("--aov", "the AOVs are EXR channels: give an output base or a .exr path, not " +
                                                  quote_input(image.outputs.front()));
  if (!o.stats_path.empty()) plan.outputs.push_back({"--stats", o.stats_path});
  if (!o.dump_rays.empty()) plan.outputs.push_back({"--dump-rays", o.dump_rays});

  plan.inputs = {o.scene, plan.lens_path};
  if (!plan.environment.path.empty()) plan.inputs.push_back(plan.environment.path);
  if (plan.aperture_mask && !TransmissionMask::is_builtin(o.aperture_mask)) plan.inputs.push_back(o.aperture_mask);
  if (o.coating != "none" && o.coating != "single" && o.coating != "multi") plan.inputs.push_back(o.coating);
  check_outputs_against(plan.outputs, plan.inputs);
  for (const auto& out : plan.outputs) check_writable(out.option, out.path);
}

// The smallest aperture a lens file row may give (lens_files/lens_checks.cpp). Below it no
// traced ray passes the stop (f/1e300 rendered a black image), and the thick-lens focus
// finds no ray near the axis (an error that blamed the lens file).
constexpr double kMinStopDiameterMm = 1e-6;
constexpr const char* kMinStopText = "1 nm a stop may have";

// Applies the image's series values to its own copy of the open lens.
void configure_image(const RenderPlan& plan, PlannedImage& image) {
  const SweepPoint& p = image.point;
  auto lens = std::make_shared<LensSystem>(*plan.open_lens);
  if (plan.iris)
    lens->set_iris({.blades = int(p.value("--blades").value_or(0)),
                    .rotation_deg = p.value("--blade-rotation").value_or(0.0),
                    .curvature = p.value("--blade-curvature").value_or(0.0)},
                   plan.aperture_mask);
  if (const auto aperture_mm = p.value("--aperture")) {
    if (*aperture_mm > lens->max_stop_diameter_mm())
      throw InputError::for_option("--aperture", "stop diameter " + format_significant(*aperture_mm) +
                                                     " mm exceeds the fully open stop of " + plan.prescription.name +
                                                     " (" + format_significant(lens->max_stop_diameter_mm()) + " mm)");
    if (*aperture_mm < kMinStopDiameterMm)
      throw InputError::for_option("--aperture", "a stop of " + format_significant(*aperture_mm) + " mm is below the " +
                                                     kMinStopText);
    lens->set_stop_diameter_mm(*aperture_mm);
  } else if (const auto f_number = p.value("--fstop")) {
    const double diameter_mm = stop_diameter_for_f_number(*lens, *f_number);
    // The stop's diameter is inversely proportional to N (the entrance pupil scales with it):
    // N_open D_open / d_min is the largest f-number.
    if (diameter_mm < kMinStopDiameterMm)
      throw InputError::for_option(
          "--fstop", "f/" + format_significant(*f_number) + " needs a stop of " + format_significant(diameter_mm, 3) +
                         " mm, below the " + kMinStopText + " (" + plan.prescription.name + ": at most f/" +
                         format_significant(plan.open_paraxial.f_number_open * lens->max_stop_diameter_mm() / kMinStopDiameterMm, 3) +
                         ")");
    lens->set_stop_diameter_mm(diameter_mm);
  }
  const std::optional<double> file_film_mm = file_film_distance_mm(plan.prescription);
  if (const auto film_mm = p.value("--film")) {
    lens->set_film_distance_mm(*film_mm);
  } else if (file_film_mm && !p.value("--focus") && !plan.focus_pixel) {
    lens->set_film_distance_mm(*file_film_mm);  // a .zmx's image surface
  } else if (!plan.focus_pixel) {
    const double focus_m = p.value("--focus").value_or(kDefaultFocusDistanceM);
    // Its errors name --focus, or the lens file for a lens that forms no real image.
    lens->set_film_distance_mm(film_distance_for_focus(*lens, focus_m));
  }
  // Before the scene loads: a rear surface reaching past the film names what put the film
  // there, the lens file's rear surface when no option did (issue 25).
  if (!plan.focus_pixel)
    check_rear_rim_clears_film(*lens, p.value("--film") ? "--film" : p.value("--focus") ? "--focus" : "");
  image.lens = std::move(lens);
}

// The renderer's settings, the camera model and the run's exposure.
void plan_rendering(RenderPlan& plan) {
  const RenderOptions& o = plan.options;
  // One exposure for the whole run, from the lens fully open (issue 3): the film irradiance
  // on axis is about pi L / (4 N^2) (Kolb et al. 1995 eq. 4 for a distant object), so
  // 4 N_open^2 / pi brings a white diffuse surface under unit radiance near 1.
  plan.realistic = o.camera_model == "realistic";
  const double n_open = plan.open_paraxial.f_number_open;
  const double base_scale = plan.realistic ? 4 * n_open * n_open / std::numbers::pi : 1.0;
  plan.exposure_scale = float(base_scale * std::exp2(o.exposure_ev));
  plan.sampling = o.lens_sampling == "rear" ? LensSampling::RearElement : LensSampling::ExitPupil;

  RenderSettings& s = plan.settings;
  s.width = plan.width;
  s.height = plan.height;
  s.spp = o.spp;
  s.max_depth = o.max_depth;
  s.seed = o.seed;
  s.threads = o.threads;
  s.quiet = o.quiet;
  s.filter = o.filter == "gaussian" ? PixelFilter::Gaussian : PixelFilter::Box;
  s.integrator = o.integrator == "light" ? Integrator::Light : o.integrator == "bdpt" ? Integrator::Bdpt : Integrator::Path;
  s.manifold_joins = o.manifold_joins == "on";
}

// Rows follow the outer sweep axis when there are two.
// Rows follow the outer sweep axis when two axes are swept (single values, such as
// --fstop 2.8 beside --blades 5,6,9 --blade-curvature 0,0.7, do not count).
int sheet_columns(const std::vector<SweepAxis>& axes, size_t images) {
  std::vector<const SweepAxis*> swept;
  for (const SweepAxis& axis : axes)
    if (axis.swept()) swept.push_back(&axis);
  if (swept.size() == 2) return int(swept[1]->values.size());
  return int(std::ceil(std::sqrt(double(images))));
}

}  // namespace

std::string shard_path(const std::string& output, const std::string& suffix, int shard, int shards) {
  return output_base(output) + suffix + ".shard-" + std::to_string(shard) + "-of-" + std::to_string(shards) + ".exr";
}

std::string checkpoint_path(const std::string& output, const std::string& suffix) {
  return output_base(output) + suffix + ".checkpoint.exr";
}

FilmGeometry RenderPlan::film() const {
  FilmGeometry film;
  film.width_px = width;
  film.height_px = height;
  film.diagonal_mm = options.film_diagonal_mm;
  return film;
}

RenderPlan make_render_plan(const RenderOptions& o, ImageFiles image_files) {
  RenderPlan plan;
  plan.options = o;
  if (o.scene.empty()) throw InputError::for_option("scene", "a scene file is required (see --help)");
  std::tie(plan.width, plan.height) = parse_resolution(o.resolution);
  check_exclusive_options(o);
  plan.axes = parse_series_axes(o);
  const std::vector<SweepPoint> all_points = make_sweep_grid(plan.axes);
  (void)total_camera_samples(uint64_t(o.spp), uint64_t(plan.width), uint64_t(plan.height), all_points.size());
  plan.series_images = int(all_points.size());
  plan.sheet_columns = sheet_columns(plan.axes, all_points.size());
  plan.shard = parse_shard(o);
  std::vector<int> indices;
  const std::vector<SweepPoint> points = select_images(o, all_points, indices);
  plan.focus_pixel = parse_focus_pixel(o, plan.width, plan.height);
  plan.environment = parse_environment(o.env);
  plan.settings.aovs = parse_aov_selection(o.aov, o.aov_camera);
  plan_iris(plan);
  check_scene_file(o.scene);
  load_lens(plan);
  plan_outputs(plan, points, indices, image_files);
  for (PlannedImage& image : plan.images) configure_image(plan, image);
  plan_rendering(plan);
  return plan;
}

}  // namespace lr
