#include "app/render_command.h"

#include "app/json_text.h"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <numbers>
#include <optional>
#include <set>

#include <tbb/global_control.h>

#include "app/contact_sheet.h"
#include "app/ray_dump.h"
#include "app/sweep.h"
#include "camera/camera_factory.h"
#include "core/error.h"
#include "core/progress.h"
#include "io/image_io.h"
#include "lens/lens_analysis.h"
#include "lens/lens_file.h"
#include "render/renderer.h"
#include "scene/accel.h"
#include "scene/load_scene.h"

namespace lr {
namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// User + system CPU time of the whole process, all threads: on a shared machine, samples per
// CPU second say more about the renderer than samples per wall-clock second.
double process_cpu_seconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  auto seconds = [](const timeval& t) { return double(t.tv_sec) + 1e-6 * double(t.tv_usec); };
  return seconds(usage.ru_utime) + seconds(usage.ru_stime);
}

// ---------- parsing of small option values ----------

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> parts;
  size_t start = 0;
  for (size_t at; (at = s.find(sep, start)) != std::string::npos; start = at + 1) parts.push_back(s.substr(start, at - start));
  parts.push_back(s.substr(start));
  return parts;
}

std::optional<double> to_double(const std::string& text) {
  double v = 0;
  const char* b = text.data();
  const char* e = b + text.size();
  while (b < e && *b == ' ') ++b;
  while (e > b && e[-1] == ' ') --e;
  if (b < e && *b == '+') ++b;
  const auto [ptr, ec] = std::from_chars(b, e, v);
  if (b == e || ec != std::errc() || ptr != e || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::vector<double> parse_numbers(const std::string& option, const std::string& text, size_t count, const std::string& what) {
  const auto parts = split(text, ',');
  std::vector<double> values;
  for (const auto& p : parts) {
    const auto v = to_double(p);
    if (!v) break;
    values.push_back(*v);
  }
  if (parts.size() != count || values.size() != count)
    throw InputError::for_option(option, "expected " + what + ", got '" + text + "'");
  return values;
}

Vec3d parse_vec3(const std::string& option, const std::string& text) {
  const auto v = parse_numbers(option, text, 3, "x,y,z");
  return {v[0], v[1], v[2]};
}

std::pair<int, int> parse_resolution(const std::string& text) {
  const auto x = text.find_first_of("xX");
  int w = 0, h = 0;
  bool ok = x != std::string::npos;
  if (ok) {
    const auto [p1, e1] = std::from_chars(text.data(), text.data() + x, w);
    const auto [p2, e2] = std::from_chars(text.data() + x + 1, text.data() + text.size(), h);
    ok = e1 == std::errc() && p1 == text.data() + x && e2 == std::errc() && p2 == text.data() + text.size() && x > 0;
  }
  if (!ok) throw InputError::for_option("--resolution", "expected WxH in pixels, e.g. 640x426, got '" + text + "'");
  if (w < 1 || h < 1 || w > 32768 || h > 32768)
    throw InputError::for_option("--resolution", "width and height must be 1 to 32768 px, got '" + text + "'");
  return {w, h};
}

std::string format_number(double v, int precision = 6) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*g", precision, v);
  return buffer;
}

// ---------- output paths ----------

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}

// Equal paths after resolving ".", ".." and symbolic links of the existing part.
std::string canonical_key(const std::string& path) {
  std::error_code ec;
  const fs::path p = fs::weakly_canonical(fs::absolute(path), ec);
  return ec ? fs::absolute(path).lexically_normal().string() : p.string();
}

// The nearest existing ancestor of an output must be a writable directory.
void check_writable(const std::string& option, const std::string& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw InputError::for_option(option, "'" + path + "' is a directory");
  fs::path dir = fs::absolute(path).parent_path();
  while (!dir.empty() && !fs::exists(dir, ec)) dir = dir.parent_path();
  if (dir.empty() || !fs::is_directory(dir, ec))
    throw InputError::for_option(option, "cannot create '" + path + "': '" + dir.string() + "' is not a directory");
  if (::access(dir.c_str(), W_OK) != 0)
    throw InputError::for_option(option, "cannot write '" + path + "': '" + dir.string() + "' is not writable");
}

// ---------- plan: everything validated before the first render ----------

struct PlannedImage {
  SweepPoint point;
  std::shared_ptr<LensSystem> lens;
  double film_mm = 0;
  double stop_mm = 0;
  double f_number = 0;
  double focus_m = 0;  // where the real lens focuses at film_mm, from the film plane
  std::vector<std::string> outputs;
  // Filled by the render.
  RenderStats stats;
  double render_cpu_s = 0;
};

struct OutputEntry {
  std::string option;
  std::string path;
};

// Removes the files this run has finished writing if the run fails before committing.
class WrittenFiles {
 public:
  ~WrittenFiles() {
    if (m_committed) return;
    for (const auto& path : m_paths) {
      std::error_code ec;
      fs::remove(path, ec);
    }
  }
  void add(const std::string& path) { m_paths.push_back(path); }
  void commit() { m_committed = true; }

 private:
  std::vector<std::string> m_paths;
  bool m_committed = false;
};

bool scene_has_light(const Scene& scene) {
  if (!scene.lights.empty() || scene.environment.present()) return true;
  std::vector<bool> emissive_material(scene.materials.size());
  for (size_t i = 0; i < scene.materials.size(); ++i) emissive_material[i] = scene.materials[i].is_emissive();
  for (const auto& inst : scene.instances) {
    const int m = scene.meshes[size_t(inst.mesh)].material;
    if (m >= 0 && emissive_material[size_t(m)]) return true;
  }
  return false;
}

Mat4 place_camera(const RenderOptions& o, const Scene& scene) {
  if (!o.look_from.empty()) {
    if (!o.camera.empty()) throw InputError::for_option("--look-from", "give either --camera or --look-from, not both");
    if (o.look_at.empty()) throw InputError::for_option("--look-at", "required with --look-from (x,y,z in metres)");
    const Vec3d from = parse_vec3("--look-from", o.look_from);
    const Vec3d at = parse_vec3("--look-at", o.look_at);
    const Vec3d up = parse_vec3("--up", o.up);
    if (length(at - from) < 1e-9) throw InputError::for_option("--look-at", "must differ from --look-from");
    if (length(cross(normalize(at - from), up)) < 1e-6)
      throw InputError::for_option("--up", "must not be parallel to the viewing direction (or zero)");
    return Mat4::look_at(from, at, up);
  }
  if (scene.cameras.empty()) {
    if (!o.camera.empty()) throw InputError::for_option("--camera", "the scene has no cameras");
    throw InputError::for_option("--look-from",
                                 "the scene has no camera: give --look-from and --look-at (x,y,z in metres)");
  }
  if (o.camera.empty()) return scene.cameras.front().world_from_camera;
  for (const auto& c : scene.cameras)
    if (c.name == o.camera) return c.world_from_camera;
  int index = -1;
  const auto [ptr, ec] = std::from_chars(o.camera.data(), o.camera.data() + o.camera.size(), index);
  if (ec == std::errc() && ptr == o.camera.data() + o.camera.size() && index >= 0 && index < int(scene.cameras.size()))
    return scene.cameras[size_t(index)].world_from_camera;
  std::string names;
  for (size_t i = 0; i < scene.cameras.size(); ++i)
    names += (i ? ", " : "") + std::to_string(i) + " '" + scene.cameras[i].name + "'";
  throw InputError::for_option("--camera", "no camera '" + o.camera + "' in the scene (cameras: " + names + ")");
}

// Autofocus (issue 5, --focus-on): the pixel's central ray is the mean of the rays that
// leave the front element from the pixel centre (the beam's axis: the chief ray where
// nothing vignettes). Its first hit gives the depth from the film plane; the film distance
// for that depth comes from real rays (film_distance_for_focus). The ray depends slightly
// on the film distance, so this repeats until the film distance settles.
double autofocus_film_distance_mm(const Accel& accel, const Mat4& world_from_film, const LensSystem& lens_in,
                                  const FilmGeometry& film, Vec2d pixel, double start_film_mm) {
  auto lens = std::make_shared<LensSystem>(lens_in);
  lens->set_film_distance_mm(start_film_mm);
  const Vec3d film_centre = world_from_film.apply_point({0, 0, 0});
  const Vec3d forward = normalize(world_from_film.apply_vector({0, 0, -1}));
  const std::string where = format_number(pixel.x, 10) + "," + format_number(pixel.y, 10);
  double film_mm = start_film_mm;
  for (int iteration = 0; iteration < 8; ++iteration) {
    const Camera camera = make_realistic_camera(world_from_film, lens, film, LensSampling::RearElement);
    constexpr int n = 24;
    Vec3d origin_sum{}, direction_sum{};
    int passed = 0;
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const CameraSample s{{pixel.x + 0.5, pixel.y + 0.5}, {(i + 0.5) / n, (j + 0.5) / n}};
        if (const auto ray = generate_ray(camera, s)) {
          origin_sum += vec_cast<double>(ray->origin);
          direction_sum += vec_cast<double>(ray->direction);
          ++passed;
        }
      }
    if (passed == 0) throw InputError::for_option("--focus-on", "no ray from pixel " + where + " passes the lens");
    const Vec3d origin = origin_sum / double(passed);
    const Vec3d direction = normalize(direction_sum);
    const auto hit = accel.intersect(Ray3f{vec_cast<float>(origin), vec_cast<float>(direction)});
    if (!hit) throw InputError::for_option("--focus-on", "pixel " + where + " sees no geometry along its central ray");
    const Vec3d point = origin + direction * double(hit->t);
    const double depth_m = dot(point - film_centre, forward);
    double next_mm = 0;
    try {
      next_mm = film_distance_for_focus(*lens, depth_m);
    } catch (const InputError& e) {
      throw InputError::for_option("--focus-on", "pixel " + where + " sees the scene at " + format_number(depth_m) +
                                                     " m from the film: " + e.message());
    }
    const bool settled = std::abs(next_mm - film_mm) < 1e-6;
    film_mm = next_mm;
    lens->set_film_distance_mm(film_mm);
    if (settled) break;
  }
  return film_mm;
}

void add_stats_fields(std::string& json, const RenderStats& s, double render_cpu_s, const std::string& indent) {
  auto field = [&](const std::string& key, double value) {
    json += indent + "\"" + key + "\": " + (std::isfinite(value) ? format_number(value, 9) : std::string("null")) + ",\n";
  };
  const double render_s = s.render_s;
  field("render_s", render_s);
  field("render_cpu_s", render_cpu_s);
  field("samples_per_cpu_s", render_cpu_s > 0 ? double(s.camera_samples) / render_cpu_s : 0);
  field("camera_samples", double(s.camera_samples));
  field("camera_rays_passed", double(s.camera_rays_passed));
  field("scene_rays", double(s.scene_rays));
  field("samples_per_s", render_s > 0 ? double(s.camera_samples) / render_s : 0);
  field("rays_per_s", render_s > 0 ? double(s.scene_rays) / render_s : 0);
  field("lens_survival", s.lens_survival());
  field("lens_survival_center", s.lens_survival_at(0.0));
  field("lens_survival_50", s.lens_survival_at(0.5));
  field("lens_survival_100", s.lens_survival_at(1.0));
  field("nonfinite_samples", double(s.nonfinite_samples));
}

struct StatsContext {
  double wall_s;
  int width, height;
  uint64_t triangles;
  std::string lens_path;
  std::string lens_sampling;
};

// The --stats document: run totals at the top level (the keys scripts read), then one
// entry per image of the series with its settings and its own figures.
std::string make_stats_json(const RenderOptions& o, const StatsContext& c, const std::vector<PlannedImage>& plan,
                            const RenderStats& total) {
  double total_cpu_s = 0;
  for (const auto& image : plan) total_cpu_s += image.render_cpu_s;
  std::string json = "{\n";
  json += "  \"wall_s\": " + format_number(c.wall_s, 9) + ",\n";
  json += "  \"cpu_s\": " + format_number(process_cpu_seconds(), 9) + ",\n";
  add_stats_fields(json, total, total_cpu_s, "  ");
  json += "  \"images\": " + std::to_string(plan.size()) + ",\n";
  json += "  \"width\": " + std::to_string(c.width) + ",\n  \"height\": " + std::to_string(c.height) + ",\n";
  json += "  \"spp\": " + std::to_string(o.spp) + ",\n  \"max_depth\": " + std::to_string(o.max_depth) + ",\n";
  json += "  \"threads\": " + std::to_string(o.threads) + ",\n";
  json += "  \"triangles\": " + std::to_string(c.triangles) + ",\n";
  json += "  \"camera_model\": " + json_string(o.camera_model) + ",\n";
  json += "  \"lens_sampling\": " + json_string(c.lens_sampling) + ",\n";
  json += "  \"lens\": " + json_string(c.lens_path) + ",\n";
  json += "  \"per_image\": [\n";
  for (size_t i = 0; i < plan.size(); ++i) {
    const PlannedImage& image = plan[i];
    json += "    {\n      \"file\": " + json_string(image.outputs.front()) + ",\n";
    json += "      \"film_distance_mm\": " + format_number(image.film_mm, 9) + ",\n";
    json += "      \"stop_diameter_mm\": " + format_number(image.stop_mm, 9) + ",\n";
    json += "      \"f_number\": " + format_number(image.f_number, 9) + ",\n";
    json += "      \"focus_distance_m\": " + (std::isfinite(image.focus_m) ? format_number(image.focus_m, 9) : "null") + ",\n";
    std::string fields;
    add_stats_fields(fields, image.stats, image.render_cpu_s, "      ");
    fields.resize(fields.size() - 2);  // drop the last ",\n"
    json += fields + "\n    }" + (i + 1 < plan.size() ? ",\n" : "\n");
  }
  return json + "  ]\n}\n";
}

void write_text_atomically(const std::string& path, const std::string& text) {
  const std::string tmp = temporary_path_for(path);
  {
    std::ofstream file(tmp, std::ios::binary);
    file << text;
    file.close();
    if (!file) throw InputError(FileLoc{path}, "cannot write file");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw InputError(FileLoc{path}, "cannot write file: " + ec.message());
  }
}

}  // namespace

bool has_image_extension(const std::string& path) {
  static const std::set<std::string> extensions = {".exr", ".png", ".tif", ".tiff", ".hdr", ".jpg", ".jpeg",
                                                   ".pfm", ".bmp", ".tga", ".ppm", ".webp"};
  return extensions.count(lower(fs::path(path).extension().string())) > 0;
}

std::string output_base(const std::string& output) {
  if (!has_image_extension(output)) return output;
  return output.substr(0, output.size() - fs::path(output).extension().string().size());
}

std::vector<std::string> output_paths_for(const std::string& output, const std::string& suffix) {
  if (has_image_extension(output)) return {output_base(output) + suffix + fs::path(output).extension().string()};
  return {output + suffix + ".exr", output + suffix + ".png"};
}

void run_render_command(const RenderOptions& o, Clock::time_point start) {
  // ---- options that need no files ----
  if (o.scene.empty()) throw InputError::for_option("scene", "a scene file is required (see --help)");
  const auto [width, height] = parse_resolution(o.resolution);

  std::vector<SweepAxis> axes;
  // CLI11 enforces these on one command line; a config file and the `render` subcommand
  // can still combine them.
  if (o.film_mm && o.focus_m) throw InputError::for_option("--film", "excludes --focus");
  if (o.aperture_mm && o.f_number) throw InputError::for_option("--aperture", "excludes --fstop");
  if (o.focus_on && (o.film_mm || o.focus_m)) throw InputError::for_option("--focus-on", "excludes --film and --focus");
  if (o.film_mm) axes.push_back({"--film", "film", parse_sweep_spec("--film", *o.film_mm)});
  if (o.focus_m) axes.push_back({"--focus", "focus", parse_sweep_spec("--focus", *o.focus_m)});
  if (o.aperture_mm) axes.push_back({"--aperture", "ap", parse_sweep_spec("--aperture", *o.aperture_mm)});
  if (o.f_number) axes.push_back({"--fstop", "f", parse_sweep_spec("--fstop", *o.f_number)});
  const std::vector<SweepPoint> points = make_sweep_grid(axes);
  const bool series = points.size() > 1;

  std::optional<Vec2d> focus_pixel;
  if (o.focus_on) {
    const auto v = parse_numbers("--focus-on", *o.focus_on, 2, "a pixel X,Y");
    if (v[0] < 0 || v[1] < 0 || v[0] >= width || v[1] >= height)
      throw InputError::for_option("--focus-on", "pixel " + *o.focus_on + " is outside the " + o.resolution + " image");
    focus_pixel = Vec2d{v[0], v[1]};
  }

  std::optional<Rgb> env_constant;
  std::string env_path;
  if (!o.env.empty()) {
    const auto parts = split(o.env, ',');
    std::vector<double> values;
    for (const auto& p : parts)
      if (const auto v = to_double(p)) values.push_back(*v);
    if (values.size() == parts.size() && (values.size() == 1 || values.size() == 3)) {
      for (const double v : values)
        if (v < 0) throw InputError::for_option("--env", "radiance must not be negative, got '" + o.env + "'");
      env_constant = values.size() == 1 ? Rgb{float(values[0]), float(values[0]), float(values[0])}
                                        : Rgb{float(values[0]), float(values[1]), float(values[2])};
    } else if (!values.empty() || o.env.find(',') != std::string::npos) {
      throw InputError::for_option("--env", "expected r,g,b, a single number or an image path, got '" + o.env + "'");
    } else {
      env_path = o.env;
      std::error_code ec;
      if (!fs::is_regular_file(env_path, ec)) throw InputError::for_option("--env", "no such file '" + env_path + "'");
    }
  }

  {
    std::error_code ec;
    if (!fs::exists(o.scene, ec)) throw InputError(FileLoc{o.scene}, "no such file");
    if (!fs::is_regular_file(o.scene, ec)) throw InputError(FileLoc{o.scene}, "not a regular file");
  }

  // ---- lens ----
  const std::string lens_path = resolve_lens_path(o.lens);
  const LensPrescription prescription = load_lens_file(lens_path, lens_file_format_from_name(o.lens_format));
  const LensSystem open_lens = [&] {
    LensSystem probe(prescription, 1.0);
    const double bfd = compute_paraxial_properties(probe).bfd_mm;
    if (bfd > 0) probe.set_film_distance_mm(bfd);
    return probe;
  }();
  const ParaxialProperties open_paraxial = compute_paraxial_properties(open_lens);

  // ---- outputs, checked against the inputs ----
  const std::string output = o.output.empty() ? "out/" + fs::path(o.scene).stem().string() : o.output;
  std::vector<PlannedImage> plan(points.size());
  std::vector<OutputEntry> outputs;
  for (size_t i = 0; i < points.size(); ++i) {
    plan[i].point = points[i];
    plan[i].outputs = output_paths_for(output, points[i].file_suffix);
    for (const auto& p : plan[i].outputs) outputs.push_back({"--output", p});
  }
  const std::string sheet_path = output_base(output) + "_sheet.png";
  if (series && o.contact_sheet) outputs.push_back({"--output", sheet_path});
  if (!o.stats_path.empty()) outputs.push_back({"--stats", o.stats_path});
  if (!o.dump_rays.empty()) outputs.push_back({"--dump-rays", o.dump_rays});

  auto check_outputs_against = [&](const std::vector<std::string>& inputs) {
    std::set<std::string> input_keys;
    for (const auto& in : inputs) input_keys.insert(canonical_key(in));
    std::set<std::string> seen;
    for (const auto& out : outputs) {
      const std::string key = canonical_key(out.path);
      if (input_keys.count(key)) throw InputError::for_option(out.option, "'" + out.path + "' is an input of this run; refusing to overwrite it");
      if (!seen.insert(key).second) throw InputError::for_option(out.option, "'" + out.path + "' would be written twice");
    }
  };
  std::vector<std::string> inputs = {o.scene, lens_path};
  if (!env_path.empty()) inputs.push_back(env_path);
  check_outputs_against(inputs);
  for (const auto& out : outputs) check_writable(out.option, out.path);

  // ---- per-image lens systems (film distance, stop) ----
  for (auto& image : plan) {
    const SweepPoint& p = image.point;
    auto lens = std::make_shared<LensSystem>(open_lens);
    if (p.aperture_mm) {
      if (*p.aperture_mm > lens->max_stop_diameter_mm())
        throw InputError::for_option("--aperture", "stop diameter " + format_number(*p.aperture_mm) +
                                                       " mm exceeds the fully open stop of " + prescription.name + " (" +
                                                       format_number(lens->max_stop_diameter_mm()) + " mm)");
      lens->set_stop_diameter_mm(*p.aperture_mm);
    } else if (p.f_number) {
      lens->set_stop_diameter_mm(stop_diameter_for_f_number(*lens, *p.f_number));
    }
    if (p.film_mm) {
      lens->set_film_distance_mm(*p.film_mm);
    } else if (!focus_pixel) {
      const double focus_m = p.focus_m.value_or(kDefaultFocusDistanceM);
      try {
        lens->set_film_distance_mm(film_distance_for_focus(*lens, focus_m));
      } catch (const InputError& e) {
        throw InputError::for_option("--focus", e.message());
      }
    }
    image.lens = lens;
  }

  // ---- threads, scene, BVH ----
  std::optional<tbb::global_control> thread_limit;
  if (o.threads > 0) thread_limit.emplace(tbb::global_control::max_allowed_parallelism, size_t(o.threads));

  LoadOptions load_options;
  load_options.scene_scale_m = o.scene_scale;
  load_options.allow_missing_textures = o.allow_missing_textures;
  load_options.two_sided_emitters = o.two_sided_emitters;
  Scene scene = load_scene(o.scene, load_options);
  if (env_constant) {
    scene.environment = Environment{};
    scene.environment.constant = *env_constant;
  } else if (!env_path.empty()) {
    scene.environment = Environment{};
    add_environment_texture(scene, env_path);
    scene.environment.scale = o.env_scale;
  }
  for (const auto& t : scene.textures)
    if (t.path != "<embedded>" && !t.path.empty()) inputs.push_back(t.path);
  check_outputs_against(inputs);
  for (const auto& w : scene.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  if (!scene_has_light(scene))
    std::fprintf(stderr, "warning: %s: the scene has no light and no --env; the image will be black\n", o.scene.c_str());
  const Mat4 world_from_film = place_camera(o, scene);
  const Accel accel(scene);

  FilmGeometry film;
  film.width_px = width;
  film.height_px = height;
  film.diagonal_mm = o.film_diagonal_mm;

  for (auto& image : plan) {
    if (focus_pixel)
      image.lens->set_film_distance_mm(autofocus_film_distance_mm(accel, world_from_film, *image.lens, film,
                                                                  *focus_pixel, image.lens->film_distance_mm()));
    image.film_mm = image.lens->film_distance_mm();
    image.stop_mm = image.lens->stop_diameter_mm();
    const ParaxialProperties para = compute_paraxial_properties(*image.lens);
    image.f_number = para.f_number;
    image.focus_m = focus_distance_for_film(*image.lens, image.film_mm);
    if (focus_pixel && !o.quiet)
      std::printf("autofocus on pixel %s: film %s mm (in focus at %s m from the film)\n", o.focus_on->c_str(),
                  format_number(image.film_mm).c_str(), format_number(image.focus_m, 4).c_str());
  }

  // One exposure for the whole run, from the lens fully open (issue 3): the film irradiance
  // on axis is about pi L / (4 N^2) (Kolb et al. 1995 eq. 4 for a distant object), so
  // 4 N_open^2 / pi brings a white diffuse surface under unit radiance near 1.
  const bool realistic = o.camera_model == "realistic";
  const double base_scale = realistic ? 4 * open_paraxial.f_number_open * open_paraxial.f_number_open / std::numbers::pi : 1.0;
  const float exposure_scale = float(base_scale * std::exp2(o.exposure_ev));
  const LensSampling sampling = o.lens_sampling == "rear" ? LensSampling::RearElement : LensSampling::ExitPupil;

  RenderSettings settings;
  settings.width = width;
  settings.height = height;
  settings.spp = o.spp;
  settings.max_depth = o.max_depth;
  settings.seed = o.seed;
  settings.threads = o.threads;
  settings.quiet = o.quiet;
  settings.filter = o.filter == "gaussian" ? PixelFilter::Gaussian : PixelFilter::Box;

  // ---- render ----
  WrittenFiles written;
  RenderStats total;
  std::vector<ImageRgb> thumbnails;
  std::vector<std::string> written_list;
  ContactSheetLayout layout;
  for (size_t i = 0; i < plan.size(); ++i) {
    const PlannedImage& image = plan[i];
    if (series && !o.quiet)
      std::printf("[%zu/%zu] film %s mm, stop %s mm (f/%s), focus %s m\n", i + 1, plan.size(),
                  format_number(image.film_mm).c_str(), format_number(image.stop_mm).c_str(),
                  format_number(image.f_number, 3).c_str(), format_number(image.focus_m, 4).c_str());
    std::fflush(stdout);
    const RealisticCamera real = make_realistic_camera(world_from_film, image.lens, film,
                                                       realistic ? sampling : LensSampling::RearElement);
    Camera camera = real;
    if (o.camera_model == "pinhole") camera = make_pinhole_matching(real);
    else if (o.camera_model == "thin-lens") camera = make_thin_lens_matching(real);

    if (i == 0 && !o.dump_rays.empty()) {
      write_ray_dump(o.dump_rays, *image.lens, film.width_mm(), film.height_mm(), o.dump_rays_points, o.dump_rays_per_point,
                     o.seed);
      written.add(o.dump_rays);
      written_list.push_back(o.dump_rays);
    }

    const double cpu_before_s = process_cpu_seconds();
    const RenderResult result = render_image(accel, camera, settings);
    plan[i].render_cpu_s = process_cpu_seconds() - cpu_before_s;
    plan[i].stats = result.stats;
    total += result.stats;

    ImageMetadata md;
    md.strings = {{"lensrender:version", LR_VERSION},
                  {"lensrender:scene", o.scene},
                  {"lensrender:lens_file", lens_path},
                  {"lensrender:lens_name", prescription.name},
                  {"lensrender:camera_model", o.camera_model},
                  {"lensrender:lens_sampling", realistic ? o.lens_sampling : "none"},
                  {"lensrender:seed", std::to_string(o.seed)},
                  {"lensrender:film_distance_mm_exact", format_number(image.film_mm, 17)}};
    md.floats = {{"lensrender:efl_mm", float(open_paraxial.efl_mm)},
                 {"lensrender:film_distance_mm", float(image.film_mm)},
                 {"lensrender:stop_diameter_mm", float(image.stop_mm)},
                 {"lensrender:f_number", float(image.f_number)},
                 {"lensrender:focus_distance_m", float(image.focus_m)},
                 {"lensrender:film_diagonal_mm", float(o.film_diagonal_mm)},
                 {"lensrender:exposure_scale", float(exposure_scale)},
                 {"lensrender:render_time_s", float(result.stats.render_s)},
                 {"lensrender:lens_survival", float(result.stats.lens_survival())}};
    md.ints = {{"lensrender:spp", o.spp}, {"lensrender:max_depth", o.max_depth}};
    for (const auto& path : image.outputs) {
      fs::create_directories(fs::absolute(path).parent_path());
      write_image(path, result.image, exposure_scale, md);
      written.add(path);
      written_list.push_back(path);
    }
    if (series && o.contact_sheet) thumbnails.push_back(make_thumbnail(result.image, layout.max_thumbnail_width_px));
  }

  if (series && o.contact_sheet) {
    std::vector<ContactSheetEntry> entries;
    for (size_t i = 0; i < plan.size(); ++i)
      entries.push_back({&thumbnails[i],
                         {"FILM " + format_number(plan[i].film_mm, 5) + " MM  STOP " + format_number(plan[i].stop_mm, 4) + " MM",
                          "F/" + format_number(plan[i].f_number, 3) + "  FOCUS " + format_number(plan[i].focus_m, 4) + " M"}});
    // Rows follow the outer sweep axis when there are two.
    layout.columns = axes.size() == 2 && axes[1].swept() && axes[0].swept() ? int(axes[1].values.size())
                                                                          : int(std::ceil(std::sqrt(double(plan.size()))));
    const ImageRgb sheet = make_contact_sheet(entries, exposure_scale, layout);
    write_image_srgb(sheet_path, sheet, 1.0f);
    written.add(sheet_path);
    written_list.push_back(sheet_path);
  }

  const double wall_s = seconds_since(start);
  if (!o.stats_path.empty()) {
    StatsContext context{wall_s, width, height, scene.stats.triangles, lens_path, realistic ? o.lens_sampling : "none"};
    const std::string json = make_stats_json(o, context, plan, total);
    fs::create_directories(fs::absolute(o.stats_path).parent_path());
    write_text_atomically(o.stats_path, json);
    written.add(o.stats_path);
  }
  written.commit();

  if (!o.quiet) {
    const double samples_per_s = total.render_s > 0 ? double(total.camera_samples) / total.render_s : 0;
    const double rays_per_s = total.render_s > 0 ? double(total.scene_rays) / total.render_s : 0;
    std::string files;
    if (written_list.size() > 3) {
      files = std::to_string(written_list.size()) + " files (" + output_base(output) + "_*)";
    } else {
      for (const auto& f : written_list) files += (files.empty() ? "" : ", ") + f;
    }
    // Survival by film radius (issue 4): bins of 5% of the half-diagonal at the centre, at
    // half-way and at the corner, where rear-element sampling wastes the most rays.
    std::string by_radius;
    if (realistic) {
      char buf[96];
      std::snprintf(buf, sizeof buf, " (centre %.1f%%, 50%% %.1f%%, corner %.1f%%)", 100.0 * total.lens_survival_at(0.0),
                    100.0 * total.lens_survival_at(0.5), 100.0 * total.lens_survival_at(1.0));
      by_radius = buf;
    }
    std::printf("lensrender: %s wall (%s rendering), %s M samples/s, %s Mrays/s, lens survival %.1f%%%s; wrote %s\n",
                format_duration(wall_s).c_str(), format_duration(total.render_s).c_str(),
                format_number(samples_per_s * 1e-6, 3).c_str(), format_number(rays_per_s * 1e-6, 3).c_str(),
                100.0 * total.lens_survival(), by_radius.c_str(), files.c_str());
    std::fflush(stdout);
  }
}

}  // namespace lr
