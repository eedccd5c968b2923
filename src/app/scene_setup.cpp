#include "app/scene_setup.h"

#include <charconv>
#include <cmath>
#include <cstdio>

#include "app/option_values.h"
#include "camera/camera_factory.h"
#include "core/error.h"
#include "scene/load_scene.h"

namespace lr {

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

namespace {

Mat4 look_from_camera(const RenderOptions& o) {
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

Mat4 place_camera(const RenderOptions& o, const Scene& scene) {
  if (!o.look_from.empty()) return look_from_camera(o);
  if (scene.cameras.empty()) {
    if (!o.camera.empty()) throw InputError::for_option("--camera", "the scene has no cameras");
    throw InputError::for_option("--look-from",
                                 "the scene has no camera: give --look-from and --look-at (x,y,z in metres)");
  }
  if (o.camera.empty()) return scene.cameras.front().world_from_camera;
  for (const auto& c : scene.cameras)
    if (c.name == o.camera) return c.world_from_camera;
  // The glTF camera's own name, when its node has another.
  for (const auto& c : scene.cameras)
    if (c.camera_name == o.camera) return c.world_from_camera;
  int index = -1;
  const auto [ptr, ec] = std::from_chars(o.camera.data(), o.camera.data() + o.camera.size(), index);
  if (ec == std::errc() && ptr == o.camera.data() + o.camera.size() && index >= 0 && index < int(scene.cameras.size()))
    return scene.cameras[size_t(index)].world_from_camera;
  std::string names;
  for (size_t i = 0; i < scene.cameras.size(); ++i)
    names += (i ? ", " : "") + std::to_string(i) + " '" + scene.cameras[i].name + "'" +
             (scene.cameras[i].camera_name.empty() || scene.cameras[i].camera_name == scene.cameras[i].name
                  ? ""
                  : " (camera '" + scene.cameras[i].camera_name + "')");
  throw InputError::for_option("--camera", "no camera " + quote_input(o.camera) + " in the scene (cameras: " + names + ")");
}

void apply_environment(const RenderPlan& plan, Scene& scene) {
  if (plan.environment.constant) {
    scene.environment = Environment{};
    scene.environment.constant = *plan.environment.constant;
  } else if (!plan.environment.path.empty()) {
    scene.environment = Environment{};
    add_environment_texture(scene, plan.environment.path);
    scene.environment.scale = plan.options.env_scale;
  }
}

struct CentralRay {
  Vec3d origin, direction;  // world, metres; unit direction
};

// The central ray of a pixel: the mean of the rays that leave the front element from the
// pixel centre (the beam's axis: the chief ray where nothing vignettes).
CentralRay central_ray(const Camera& camera, Vec2d pixel, const std::string& where) {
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
  return {origin_sum / double(passed), normalize(direction_sum)};
}

// Autofocus (issue 5, --focus-on): the first hit of the pixel's central ray gives the depth
// from the film plane; the film distance for that depth comes from real rays
// (film_distance_for_focus). The ray depends slightly on the film distance, so this repeats
// until the film distance settles.
double autofocus_film_distance_mm(const Accel& accel, const Mat4& world_from_film, const LensSystem& lens_in,
                                  const FilmGeometry& film, Vec2d pixel, double start_film_mm) {
  auto lens = std::make_shared<LensSystem>(lens_in);
  lens->set_film_distance_mm(start_film_mm);
  const Vec3d film_centre = world_from_film.apply_point({0, 0, 0});
  const Vec3d forward = normalize(world_from_film.apply_vector({0, 0, -1}));
  const std::string where = format_significant(pixel.x, 10) + "," + format_significant(pixel.y, 10);
  double film_mm = start_film_mm;
  for (int iteration = 0; iteration < 8; ++iteration) {
    const Camera camera = make_realistic_camera(world_from_film, lens, film, LensSampling::RearElement);
    const CentralRay ray = central_ray(camera, pixel, where);
    const auto hit = accel.intersect(Ray3f{vec_cast<float>(ray.origin), vec_cast<float>(ray.direction)}, Visibility::CameraRay);
    if (!hit) throw InputError::for_option("--focus-on", "pixel " + where + " sees no geometry along its central ray");
    const Vec3d point = ray.origin + ray.direction * double(hit->t);
    const double depth_m = dot(point - film_centre, forward);
    double next_mm = 0;
    try {
      next_mm = film_distance_for_focus(*lens, depth_m);
    } catch (const InputError& e) {
      throw InputError::for_option("--focus-on", "pixel " + where + " sees the scene at " + format_significant(depth_m) +
                                                     " m from the film: " + e.message());
    }
    const bool settled = std::abs(next_mm - film_mm) < 1e-6;
    film_mm = next_mm;
    lens->set_film_distance_mm(film_mm);
    if (settled) break;
  }
  return film_mm;
}

// The scene file with the run's load options; its files become plan.scene_files and inputs.
Scene load_planned_scene_file(RenderPlan& plan) {
  const RenderOptions& o = plan.options;
  LoadOptions load_options;
  load_options.scene_scale_m = o.scene_scale;
  load_options.allow_missing_textures = o.allow_missing_textures;
  load_options.two_sided_emitters = o.two_sided_emitters;
  Scene scene = load_scene(o.scene, load_options);
  plan.scene_files = scene.files_read;
  plan.inputs.insert(plan.inputs.end(), scene.files_read.begin(), scene.files_read.end());
  check_outputs_against(plan.outputs, plan.inputs);
  return scene;
}

}  // namespace

std::unique_ptr<const LoadedScene> load_planned_scene(RenderPlan& plan) {
  const RenderOptions& o = plan.options;
  auto loaded = std::make_unique<LoadedScene>();
  Scene& scene = loaded->scene;
  scene = load_planned_scene_file(plan);
  apply_environment(plan, scene);
  for (const auto& w : scene.warnings) std::fprintf(stderr, "warning: %s\n", printable_message(w).c_str());
  if (!scene_has_light(scene))
    std::fprintf(stderr, "warning: %s: the scene has no light and no --env; the image will be black\n",
                 printable_inline(o.scene).c_str());
  loaded->world_from_film = place_camera(o, scene);
  loaded->accel = std::make_unique<Accel>(scene);
  return loaded;
}

void find_scene_files(RenderPlan& plan) { (void)load_planned_scene_file(plan); }

void focus_planned_images(RenderPlan& plan, const LoadedScene& loaded) {
  const FilmGeometry film = plan.film();
  for (PlannedImage& image : plan.images) {
    if (plan.focus_pixel)
      image.lens->set_film_distance_mm(autofocus_film_distance_mm(*loaded.accel, loaded.world_from_film, *image.lens,
                                                                  film, *plan.focus_pixel, image.lens->film_distance_mm()));
    image.film_mm = image.lens->film_distance_mm();
    image.stop_mm = image.lens->stop_diameter_mm();
    image.f_number = compute_paraxial_properties(*image.lens).f_number;
    // A focus distance asked for is recorded as given: beyond ~1e6 focal lengths the film
    // distance (rounded to 1e-15 of itself) no longer resolves it.
    const std::optional<double> asked_m = image.point.value("--focus");
    image.focus_m = asked_m ? *asked_m : focus_distance_for_film(*image.lens, image.film_mm);
    if (plan.focus_pixel && !plan.options.quiet)
      std::printf("autofocus on pixel %s: film %s mm (in focus at %s m from the film)\n",
                  printable_inline(*plan.options.focus_on).c_str(), format_significant(image.film_mm).c_str(),
                  format_significant(image.focus_m, 4).c_str());
  }
}

}  // namespace lr
