// Exit-pupil sampling benchmark (issue 4): for each shipped lens (lenses/*.dat), focused at
// 10 m on a full-frame film (43.27 mm diagonal), fully open and at half the stop diameter:
//  - lens survival (fraction of camera samples whose ray leaves the front element) with
//    rear-element and exit-pupil sampling at the film centre, 50% and 100% of the half-diagonal;
//  - exit-pupil table build time;
//  - variance of the irradiance estimate per camera sample (mean over film points spread
//    evenly in radius) and the time per sample, both modes; variance x time is the cost of a
//    given noise level, so rear/pupil of that product is the speed-up at equal render time;
//  - the lens stage of the renderer: thread CPU time per camera ray of generate_ray and
//    generate_rays_batch (64 at a time) for the double Gauss on a 512 x 512 film, samples in
//    the renderer's order (16 x 16 tiles, 16 per pixel), and of the matched pinhole.
// Usage: pupil_bench [samples_per_point] (run from the repository root).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <time.h>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "camera/camera.h"
#include "camera/camera_factory.h"
#include "core/rng.h"
#include "lens_files/lens_file.h"
#include "optics/lens_analysis.h"
#include "pupils/exit_pupil.h"

namespace {

using namespace lr;

struct ModeStats {
  double variance = 0;      // per camera sample, mean over film points
  double ns_per_sample = 0;
  double survival = 0;      // over all film points
};

ModeStats measure(const RealisticCamera& camera, int n_points, int samples_per_point) {
  const double half_diag = 0.5 * camera.film.diagonal_mm;
  double var_sum = 0;
  long long passed = 0, total = 0;
  double seconds = 0;
  std::vector<double> w(static_cast<size_t>(samples_per_point));
  for (int p = 0; p < n_points; ++p) {
    // Film points at radii (p + 1/2) / n of the half-diagonal, at varying angles.
    const double r = half_diag * (p + 0.5) / n_points, phi = 2.399963 * p;
    const Vec2d x{r * std::cos(phi), r * std::sin(phi)};
    Pcg32 rng(uint64_t(p) + 17);
    const auto t0 = std::chrono::steady_clock::now();
    for (int k = 0; k < samples_per_point; ++k) {
      const auto ray = generate_lens_ray(camera, x, {rng.next_double(), rng.next_double()});
      w[size_t(k)] = ray ? ray->weight : 0.0;
    }
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    double mean = 0;
    for (double v : w) mean += v;
    mean /= samples_per_point;
    double var = 0;
    for (double v : w) {
      var += (v - mean) * (v - mean);
      passed += v > 0;
    }
    var_sum += var / (samples_per_point - 1);
    total += samples_per_point;
  }
  return {var_sum / n_points, 1e9 * seconds / double(total), double(passed) / double(total)};
}

double thread_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

// ns of thread CPU time per camera ray, one by one or in batches of kCameraRayBatch, over a
// 512 x 512 film in the renderer's order: 16 x 16 tiles, 16 samples per pixel, each tile's
// samples drawn (untimed) into a buffer that stays in cache, as the renderer's chunks do.
double camera_ns_per_ray(const Camera& camera, bool batched) {
  constexpr int res = 512, tile = 16, spp = 16;
  std::vector<CameraSample> samples(size_t(tile * tile * spp));
  std::vector<std::optional<CameraRay>> rays(samples.size(), CameraRay{});
  Pcg32 rng(3);
  double seconds = 0;
  for (int ty = 0; ty < res; ty += tile)
    for (int tx = 0; tx < res; tx += tile) {
      size_t i = 0;
      for (int y = ty; y < ty + tile; ++y)
        for (int x = tx; x < tx + tile; ++x)
          for (int k = 0; k < spp; ++k)
            samples[i++] = {{x + rng.next_double(), y + rng.next_double()}, {rng.next_double(), rng.next_double()}};
      const double t0 = thread_cpu_seconds();
      if (batched) {
        for (size_t j = 0; j < samples.size(); j += kCameraRayBatch)
          generate_rays_batch(camera, std::span(samples).subspan(j, kCameraRayBatch),
                              std::span(rays).subspan(j, kCameraRayBatch));
      } else {
        for (size_t j = 0; j < samples.size(); ++j) rays[j] = generate_ray(camera, samples[j]);
      }
      seconds += thread_cpu_seconds() - t0;
    }
  return 1e9 * seconds / (double(res) * res * spp);
}

void print_lens_stage() {
  auto lens = std::make_shared<LensSystem>(load_lens_file("lenses/dgauss.dat"), 36.36);
  const FilmGeometry film{512, 512, 43.27};
  const RealisticCamera pupil = make_realistic_camera(Mat4::identity(), lens, film, LensSampling::ExitPupil);
  const RealisticCamera rear = make_realistic_camera(Mat4::identity(), lens, film, LensSampling::RearElement);
  std::printf("\nlens stage, lenses/dgauss.dat film 36.36 mm, 512x512 x 16 samples, ns of thread CPU time per camera ray:\n");
  std::printf("  realistic pupil: generate_ray %.0f, generate_rays_batch %.0f\n", camera_ns_per_ray(pupil, false),
              camera_ns_per_ray(pupil, true));
  std::printf("  realistic rear:  generate_ray %.0f, generate_rays_batch %.0f\n", camera_ns_per_ray(rear, false),
              camera_ns_per_ray(rear, true));
  std::printf("  matched pinhole: generate_rays_batch %.0f (target for the lens stage: <= 100)\n",
              camera_ns_per_ray(make_pinhole_matching(pupil), true));
}

}  // namespace

int main(int argc, char** argv) {
  const int samples = argc > 1 ? std::max(100, std::atoi(argv[1])) : 20000;
  std::vector<std::string> paths;
  for (const auto& e : std::filesystem::directory_iterator("lenses"))
    if (e.is_regular_file() && e.path().extension() == ".dat") paths.push_back(e.path().string());
  std::sort(paths.begin(), paths.end());
  const FilmGeometry film{600, 400, 43.27};
  std::printf("%-28s %6s %7s | %-23s | %-23s | %-15s | %-21s | %-21s | %s\n", "lens", "stop", "film",
              "survival rear 0/50/100%", "survival pupil 0/50/100", "build wall/cpu s", "rear var, ns/sample",
              "pupil var, ns/sample", "rear/pupil var*time");
  for (const std::string& path : paths) {
    auto lens = std::make_shared<LensSystem>(load_lens_file(path), 50.0);
    lens->set_film_distance_mm(film_distance_for_focus(*lens, 10.0));
    for (const double stop_scale : {1.0, 0.5}) {
      lens->set_stop_diameter_mm(stop_scale * lens->max_stop_diameter_mm());
      const RealisticCamera rear = make_realistic_camera(Mat4::identity(), lens, film, LensSampling::RearElement);
      // Build time: wall clock (as the renderer sees it) and process CPU time over all
      // threads (what it costs when the machine is shared).
      const std::clock_t cpu0 = std::clock();
      const RealisticCamera pupil = make_realistic_camera(Mat4::identity(), lens, film, LensSampling::ExitPupil);
      const double build_cpu_s = double(std::clock() - cpu0) / CLOCKS_PER_SEC;
      const double fractions[] = {0.0, 0.5, 1.0};
      const FieldSurvey survey = compute_field_survey(*lens, 0.5 * film.diagonal_mm, fractions, samples);
      const ModeStats r = measure(rear, 16, samples), p = measure(pupil, 16, samples);
      const double ratio = p.variance > 0 ? (r.variance * r.ns_per_sample) / (p.variance * p.ns_per_sample) : 0.0;
      std::printf("%-28s %6.2f %7.3f | %5.1f%% %5.1f%% %5.1f%%   | %5.1f%% %5.1f%% %5.1f%%   | %6.3f / %6.3f | %9.3g %9.0f  | %9.3g %9.0f  | %.2f\n",
                  path.c_str(), lens->stop_diameter_mm(), lens->film_distance_mm(),
                  100 * survey.points[0].survival_rear, 100 * survey.points[1].survival_rear,
                  100 * survey.points[2].survival_rear, 100 * survey.points[0].survival_pupil,
                  100 * survey.points[1].survival_pupil, 100 * survey.points[2].survival_pupil,
                  pupil.pupil->build_seconds(), build_cpu_s, r.variance, r.ns_per_sample, p.variance, p.ns_per_sample, ratio);
    }
  }
  print_lens_stage();
  return 0;
}
