#include "app/ray_dump.h"

#include <cstdio>
#include <optional>
#include <vector>

#include "core/error.h"
#include "core/rng.h"
#include "core/sampling.h"
#include "io/output_file.h"

namespace lr {

void write_ray_dump(const std::string& csv_path, const LensSystem& lens, double film_width_mm, double film_height_mm,
                    int film_points_per_axis, int rays_per_point, uint64_t seed) {
  LR_CHECK(film_points_per_axis >= 1 && rays_per_point >= 1);
  // Through OutputFile (a temporary renamed into place, or written through a device or
  // link), in 1 MB pieces.
  std::optional<OutputFile> file;
  try {
    file.emplace(csv_path);
  } catch (const InputError& e) {
    throw InputError::for_option("--dump-rays", e.what());
  }
  std::string out = "ray_id,film_x_mm,film_y_mm,step,surface,x_mm,y_mm,z_mm,fate\n";
  auto flush = [&](size_t at_least) {
    if (out.size() < at_least) return;
    try {
      file->write(out);
    } catch (const InputError& e) {
      throw InputError::for_option("--dump-rays", e.what());
    }
    out.clear();
  };
  char line[256];
  std::vector<LensHit> path;
  const double rear_radius = lens.rear_aperture_radius_mm();
  const int n = film_points_per_axis;
  for (int iy = 0; iy < n; ++iy) {
    for (int ix = 0; ix < n; ++ix) {
      const int point = iy * n + ix;
      const double fx = n == 1 ? 0.0 : film_width_mm * ((ix + 0.5) / n - 0.5);
      const double fy = n == 1 ? 0.0 : film_height_mm * ((iy + 0.5) / n - 0.5);
      for (int k = 0; k < rays_per_point; ++k) {
        const long ray_id = long(point) * rays_per_point + k;
        Sampler sampler(seed, uint64_t(point), uint32_t(k));
        const Vec2d disk = concentric_sample_disk(sampler.get_2d_double());
        const Vec3d start{fx, fy, 0};
        const Vec3d target{rear_radius * disk.x, rear_radius * disk.y, lens.rear_z_mm()};
        path.clear();
        LensRay exit_ray;
        const TraceOutcome outcome = lens.trace_from_film({start, normalize(target - start)}, &exit_ray, &path);
        auto row = [&](int step, int surface, const Vec3d& p, const char* fate) {
          std::snprintf(line, sizeof line, "%ld,%.9g,%.9g,%d,%d,%.9g,%.9g,%.9g,%s\n", ray_id, fx, fy, step, surface, p.x,
                        p.y, p.z, fate);
          out += line;
        };
        row(0, -1, start, "start");
        for (size_t s = 0; s < path.size(); ++s) row(int(s) + 1, path[s].surface, path[s].point, to_string(path[s].fate));
        if (outcome.passed()) row(int(path.size()) + 1, -1, exit_ray.origin + exit_ray.direction, "exit");
        flush(1 << 20);
      }
    }
  }
  flush(0);
  try {
    file->commit();
  } catch (const InputError& e) {
    throw InputError::for_option("--dump-rays", e.what());
  }
}

}  // namespace lr
