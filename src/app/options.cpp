#include "app/options.h"

#include <charconv>
#include <cmath>
#include <functional>

#include <CLI/CLI.hpp>

#include "app/aperture_mask.h"
#include "core/error.h"
#include "optics/lens_system.h"

namespace lr {
namespace {

// A real number validator. CLI11's Range lets NaN through (every comparison with NaN is
// false) and prints its bounds with std::to_string (PositiveNumber's upper bound is a
// 309-digit DBL_MAX); this one rejects NaN and infinities and says what it wants.
CLI::Validator real_number(const std::string& requirement, std::function<bool(double)> accept) {
  return CLI::Validator(
      [requirement, accept](std::string& text) -> std::string {
        double v = 0;
        if (!CLI::detail::lexical_cast(text, v) || !std::isfinite(v) || !accept(v))
          return "must be " + requirement + ", got " + quote_input(text);
        return {};
      },
      "NUMBER");
}

// The random seed: a whole number that fits 64 bits. CLI11's unsigned conversion lets "-1"
// wrap to 2^64 - 1.
CLI::Validator seed_number() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        uint64_t v = 0;
        const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
        if (text.empty() || ec != std::errc() || ptr != text.data() + text.size())
          return "must be a whole number from 0 to 18446744073709551615, got " + quote_input(text);
        return {};
      },
      "UINT64");
}

}  // namespace

CLI::Validator positive_whole_number() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        int v = 0;
        const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
        if (text.empty() || ec != std::errc() || ptr != text.data() + text.size() || v < 1)
          return "must be positive (a whole number from 1 to 2147483647), got " + quote_input(text);
        return {};
      },
      "INT");
}

namespace {

// A string option whose absence is distinguishable from an empty value.
CLI::Option* add_optional(CLI::App& app, const std::string& name, std::optional<std::string>& target,
                          const std::string& description) {
  return app.add_option_function<std::string>(name, [&target](const std::string& value) { target = value; }, description);
}

}  // namespace

void add_render_options(CLI::App& app, RenderOptions& o) {
  // An option given twice (say in a script and again by hand) takes the last value.
  app.option_defaults()->always_capture_default()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);

  app.add_option("scene", o.scene, "Scene file: glTF 2.0 (.gltf, .glb) or Wavefront OBJ (.obj)");
  app.add_option("-o,--output", o.output,
                 "Output path. Without an image extension it is a base name and BASE.exr (linear film "
                 "irradiance) and BASE.png (sRGB) are written; with one (.exr .png .tif .hdr .jpg ...) that "
                 "one file is written. Default: out/<scene name>")
      ->default_str("out/<scene name>");

  const std::string sweep = " A list a,b,c or a range start:stop:count renders a series.";
  auto* film = add_optional(app, "--film", o.film_mm,
                              "Film distance, rear lens vertex to film [mm]." + sweep)
                   ->default_str("a .zmx's image surface, else from --focus");
  auto* focus = add_optional(app, "--focus", o.focus_m,
                               "Focus distance from the film plane [m], or inf; sets the film distance with "
                               "real rays." + sweep)
                    ->default_str(std::to_string(int(kDefaultFocusDistanceM)));
  auto* focus_on = add_optional(app, "--focus-on", o.focus_on,
                                  "Autofocus on pixel X,Y [px from the top-left]: focus at the scene depth "
                                  "along that pixel's central ray")
                       ->default_str("");
  film->excludes(focus)->excludes(focus_on);
  focus->excludes(focus_on);
  auto* aperture = add_optional(app, "--aperture", o.aperture_mm,
                                  "Aperture stop diameter [mm]." + sweep)
                       ->default_str("fully open");
  auto* fstop = add_optional(app, "--fstop", o.f_number,
                               "f-number N = EFL / entrance-pupil diameter [1]; sets the stop diameter." + sweep)
                    ->default_str("fully open");
  aperture->excludes(fstop);
  add_optional(app, "--blades", o.blades,
               "Iris blades N >= 3 (0: the circular stop). The iris has the area of the circular stop of the "
               "--aperture / --fstop diameter (exposure follows the f-number); its corners stay inside the "
               "fully open stop, so fully open the blades are retracted." + sweep)
      ->default_str("0");
  add_optional(app, "--blade-rotation", o.blade_rotation_deg,
               "Iris rotation [deg], counter-clockwise seen from the film; 0 puts a corner straight up." + sweep)
      ->default_str("0");
  add_optional(app, "--blade-curvature", o.blade_curvature,
               "Blade edges: 0 straight (a polygon) ... 1 a circle; each edge is the arc of radius R / C "
               "through two corners (R: the corners' radius)." + sweep)
      ->default_str("0");
  app.add_option("--aperture-mask", o.aperture_mask,
                 "Transmission mask over the stop: a grey image (PNG/EXR, values as stored in [0,1], row 0 at the "
                 "top seen from the film) or a built-in: star, pentagon, square, gaussian")
      ->default_str("none")
      ->check(aperture_mask_value());

  app.add_option("--spp", o.spp, "Camera samples per pixel")->check(CLI::Range(1, 1 << 20));
  app.add_option("--resolution", o.resolution, "Image size WxH [px]");
  app.add_option("--lens", o.lens,
                 "Lens prescription: a file path or a shipped lens name (dgauss, telephoto, fisheye, wide, ...)");
  app.add_option("--lens-format", o.lens_format, "Lens file format")
      ->check(CLI::IsMember({"auto", "pbrt", "axpos", "iset", "zemax", "json"}));
  app.add_option("--lens-scale", o.lens_scale,
                 "Scale every length of the prescription by F (radii, thicknesses, apertures): EFL and pupils "
                 "scale by F, the f-number stays")
      ->check(real_number("a positive factor", [](double v) { return v > 0; }));
  // 0 stands for "not given" (a Slurm script repeats every option with its value).
  app.add_option("--efl", o.efl_mm,
                 "Scale the prescription to this paraxial focal length [mm] (a patent lens normalised to 1 or "
                 "100 mm at the focal length wanted); 0: the file's")
      ->check(real_number("a positive number of mm (0: the file's)", [](double v) { return v >= 0; }));
  app.add_option("--film-diag", o.film_diagonal_mm, "Film diagonal [mm] (43.27 = 36x24 full frame)")
      ->check(real_number("a positive number of mm", [](double v) { return v > 0; }));
  app.add_option("--camera", o.camera,
                 "Scene camera by name or index. Default: the scene's first camera, else --look-from/--look-at")
      ->default_str("first scene camera");
  auto* look_from = app.add_option("--look-from", o.look_from, "Film centre position x,y,z [m] (instead of a scene camera)")
                        ->default_str("");
  app.add_option("--look-at", o.look_at, "Point the optical axis passes through x,y,z [m]")->default_str("")->needs(look_from);
  app.add_option("--up", o.up, "Up direction x,y,z (with --look-from)");
  app.add_option("--scene-scale", o.scene_scale,
                 "Metres per scene unit: an OBJ's unit, or a glTF resized (0.001 for a model in millimetres)")
      ->check(real_number("a positive number of metres", [](double v) { return v > 0; }));
  app.add_option("--env", o.env,
                 "Environment light: constant radiance r,g,b or v [W/(m^2 sr)], or a lat-long .hdr/.exr image")
      ->default_str("the scene's, else none");
  app.add_option("--env-scale", o.env_scale, "Multiplier for an --env image")->check(real_number("a number >= 0", [](double v) { return v >= 0; }));
  app.add_flag("--allow-missing-textures", o.allow_missing_textures,
               "A missing texture becomes a warning and a grey fallback instead of an error");
  app.add_flag("--two-sided-emitters", o.two_sided_emitters,
               "OBJ: Ke emitters emit from both faces (default: the front face, counter-clockwise winding, only)");
  app.add_option("--max-depth", o.max_depth, "Maximum path vertices after the camera")->check(CLI::Range(1, 1000));
  app.add_option("--integrator", o.integrator,
                 "path: paths from the camera with next-event estimation (the default; best for diffuse light and "
                 "what is seen in mirrors and glass). light: paths also start on the lights (area, point, spot, "
                 "directional, environment), bounce off a mirror or smooth glass and are joined to the camera "
                 "through the lens: caustics (light focused by glass and mirrors onto diffuse surfaces), which "
                 "path tracing leaves as fireflies; the lamps' own points are joined too (out-of-focus lamps seen "
                 "directly) and, with --manifold-joins, through mirrors and glass; camera paths take everything "
                 "else. bdpt: bidirectional path "
                 "tracing, a camera path and a light path per sample joined in every way and weighted by multiple "
                 "importance sampling (caustics, light through glass, small lamps seen in mirrors). Same image in "
                 "the limit; --max-depth counts the same vertices (docs/light-transport.md)")
      ->check(CLI::IsMember({"path", "light", "bdpt"}));
  app.add_option("--manifold-joins", o.manifold_joins,
                 "light and bdpt (scenes with a mirror or smooth glass; every camera model): join lamp points to the "
                 "lens through one reflection, reflections on two objects, or a glass object (through it, or reflected "
                 "once or twice inside it), and diffuse points to lamp points through one reflection or into and out "
                 "of a glass object; the reflection and refraction points are found "
                 "by Newton's method (manifold next-event estimation), so small lamps seen in chrome and glass become "
                 "out-of-focus discs instead of fireflies, at several times the time per sample "
                 "(docs/light-transport.md)")
      ->default_str("on")
      ->check(CLI::IsMember({"on", "off"}));
  app.add_option("--seed", o.seed, "Random seed (same seed: bit-identical image for any --threads)")
      ->check(seed_number());
  app.add_option("--threads", o.threads, "Worker threads (0 = all cores)")->check(CLI::Range(0, 4096));
  app.add_option("--exposure", o.exposure_ev,
                 "Exposure correction for the PNG [EV], added to the default (4 N_open^2 / pi for the real "
                 "lens, so a white diffuse surface under unit radiance is ~1 fully open; 1 for pinhole and "
                 "thin lens)")
      ->check(real_number("a number of EV from -50 to 50", [](double v) { return v >= -50 && v <= 50; }));
  app.add_option("--camera-model", o.camera_model,
                 "realistic: trace the lens; pinhole / thin-lens: matched placement and field of view")
      ->check(CLI::IsMember({"realistic", "thin-lens", "pinhole"}));
  app.add_option("--lens-sampling", o.lens_sampling,
                 "Where camera rays aim: pupil (exit-pupil bounds, few dead rays) or rear (the rear element disk)")
      ->check(CLI::IsMember({"pupil", "rear"}));
  app.add_option("--dispersion", o.dispersion,
                 "auto: the lens disperses when its file gives Abbe numbers or glass names (each camera sample "
                 "then carries a wavelength, 380-780 nm, and the film weights it by the sRGB sensitivities); "
                 "on: the same, and an error for a lens without such data; off: every glass at its d-line "
                 "(587.6 nm) index, the image without colour errors")
      ->check(CLI::IsMember({"auto", "on", "off"}))
      ->capture_default_str();
  app.add_option("--lens-reflections", o.lens_reflections,
                 "Reflections a ray may make inside the lens (0: off, the sequential lens; 2: the ghosts; more: "
                 "veiling glare). Each surface reflects or refracts with its Fresnel or coating reflectance")
      ->check(CLI::Range(0, LensPath::kCapacity));
  app.add_option("--coating", o.coating,
                 "Coating of the air-glass surfaces the lens file does not coat, with --lens-reflections: none "
                 "(bare glass), single (MgF2 a quarter wave at 550 nm), multi (quarter-half-quarter) or a JSON "
                 "coating file (lenses/FORMAT.md)")
      ->capture_default_str();
  app.add_option("--sensor-reflectance", o.sensor_reflectance,
                 "Specular reflectance of the film plane (sensor and cover glass) back into the lens, with "
                 "--lens-reflections; the film records the rest")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--filter", o.filter, "Pixel reconstruction filter")->check(CLI::IsMember({"box", "gaussian"}));
  app.add_option("--aov", o.aov,
                 "Extra EXR channels, comma-separated: Z (depth along the axis from the film plane, m), N (world "
                 "normal N.X/Y/Z), albedo (albedo.R/G/B), P (world position P.X/Y/Z, m), id (objectId = glTF node "
                 "or OBJ shape, materialId; names in BASE.ids.json), coc (diameter of the lens's blur spot of the "
                 "point seen, mm on the film, traced through the lens), variance (of the pixel mean, "
                 "variance.R/G/B), spp (samples in the pixel), or all. Each is the mean over the pixel's samples "
                 "(docs/aov.md)")
      ->default_str("");
  app.add_option("--aov-camera", o.aov_camera,
                 "Rays the geometric AOVs follow: render (the render's camera rays, through the lens) or pinhole "
                 "(the matched pinhole through the same raster positions: sharp ground truth)")
      ->check(CLI::IsMember({"render", "pinhole"}));
  app.add_option("--dump-rays", o.dump_rays,
                 "Write every surface hit of a sample of camera rays through the lens to FILE.csv (first image)")
      ->default_str("");
  app.add_option("--dump-rays-points", o.dump_rays_points, "Film points per axis for --dump-rays (a centred grid)")
      ->check(CLI::Range(1, 1000));
  app.add_option("--dump-rays-per-point", o.dump_rays_per_point, "Rays per film point for --dump-rays")
      ->check(CLI::Range(1, 100000));
  app.add_option("--stats", o.stats_path,
                 "Write timings and counters to FILE.json: wall_s (whole run), render_s, samples_per_s (camera "
                 "samples), rays_per_s (scene rays: Embree intersections + shadow rays), lens_survival (fraction "
                 "of camera samples leaving the front element; also _center, _50, _100 by film radius), "
                 "nonfinite_samples, and per_image entries for a series")
      ->default_str("");
  app.add_flag("!--no-contact-sheet", o.contact_sheet, "Do not write BASE_sheet.png for a series");
  app.add_flag("-q,--quiet", o.quiet, "No progress bar and no summary line (warnings and errors still print)");

  const std::string distributed = "Distributed renders (docs/distributed.md)";
  app.add_option("--shard", o.shard,
                 "Render shard K of N: samples [(K-1) spp/N, K spp/N) of every pixel, written as the exact "
                 "partial sums BASE.shard-K-of-N.exr (one per image of a series) for `lensrender merge`")
      ->default_str("")
      ->group(distributed);
  app.add_option("--image", o.image, "Render only image I (1-based, in file-name order) of a series")
      ->default_str("all")
      ->check(positive_whole_number())
      ->group(distributed);
  app.add_option("--checkpoint", o.checkpoint_s,
                 "Write the partial sums atomically every SECONDS [s] (BASE.checkpoint.exr, or the shard file "
                 "with --shard), and on SIGINT/SIGTERM; --resume continues from it")
      ->default_str("off")
      ->check(real_number("positive (a number of seconds above 0)", [](double v) { return v > 0; }))
      ->group(distributed);
  app.add_flag("--resume", o.resume,
               "Continue from the checkpoint of the same command (bit-identical to an uninterrupted render); "
               "starts afresh when there is none")
      ->group(distributed);
}

RenderOptions parse_render_arguments(const std::vector<std::string>& arguments) {
  RenderOptions options;
  CLI::App app{"lensrender render"};
  app.set_help_flag();  // no --help: it would end the parse without an error
  add_render_options(app, options);
  std::vector<std::string> last_first(arguments.rbegin(), arguments.rend());  // CLI11's order
  app.parse(last_first);
  return options;
}

}  // namespace lr
