// Lens tracing microbenchmark (issue 2): ns per traced camera ray through each shipped lens,
// film -> scene, single thread, fixed seed. Rays start at film points uniform over a
// 36 x 24 mm film and aim at points uniform on the rear element's disk (concentric map),
// as the rear-element camera samples them; the film sits at infinity focus.
//
// Usage (from the repository root): lens_bench [rays_per_lens] [lens files...]
// Times are this thread's CPU time, best of 5 runs. Columns: survival fraction; scalar trace_from_film ns/ray over all rays, over the rays
// that pass and over those that die (each subset timed on its own); the 64-ray SoA batch
// (trace_from_film_batch) ns/ray over all rays.
// A second table traces the same lens (dgauss.dat, or the first lens given) with its curved
// surfaces as spheres, as conics (k = 1e-6: the closed-form conic intersection) and as even
// aspheres (k = 1e-6 and A4 giving 1 um at the rim; and A4..A16 giving 1 um in all: the
// Newton search), for the cost of a surface kind per ray; the geometry is the same to a
// micrometre, so are the rays' fates.
//
// `lens_bench --batch-only sphere|conic|asphere|asphere16 [rays] [lens]` traces that table's rays once
// through the batch tracer with the lens's curved surfaces of that kind and prints how many
// passed: for instruction counts, e.g. valgrind --tool=callgrind
// --toggle-collect='lr::LensSystem::trace_from_film_batch*' (repeatable on a shared machine).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <time.h>
#include <vector>

#include "core/error.h"
#include "core/rng.h"
#include "core/sampling.h"
#include "lens_files/lens_file.h"
#include "optics/lens_analysis.h"
#include "optics/lens_system.h"
#include "optics/shipped_data.h"

namespace {

using namespace lr;

std::vector<LensRay> make_rays(const LensSystem& lens, int n, uint64_t seed) {
  Pcg32 rng(seed);
  std::vector<LensRay> rays(n);
  const double r = lens.rear_aperture_radius_mm();
  for (LensRay& ray : rays) {
    const Vec3d film{(rng.next_double() - 0.5) * 36.0, (rng.next_double() - 0.5) * 24.0, 0.0};
    const Vec2d d = concentric_sample_disk({rng.next_double(), rng.next_double()});
    ray = {film, normalize(Vec3d{d.x * r, d.y * r, lens.rear_z_mm()} - film)};
  }
  return rays;
}

// CPU time of this thread, ns: on a shared machine it leaves out the time other processes
// hold the core (wall-clock time there can be several times longer).
double thread_cpu_ns() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) * 1e9 + double(ts.tv_nsec);
}

// Best of `repeats` runs, ns per ray.
template <class F>
double time_ns_per_ray(size_t n, int repeats, F&& run) {
  double best = 1e300;
  for (int k = 0; k < repeats; ++k) {
    const double t0 = thread_cpu_ns();
    run();
    best = std::min(best, (thread_cpu_ns() - t0) / double(std::max<size_t>(n, 1)));
  }
  return best;
}

volatile double g_sink;

double time_scalar(const LensSystem& lens, const std::vector<LensRay>& rays, int repeats) {
  if (rays.empty()) return 0;
  return time_ns_per_ray(rays.size(), repeats, [&] {
    double sink = 0;
    for (const LensRay& r : rays) {
      LensRay out;
      const TraceOutcome o = lens.trace_from_film(r, &out);
      sink += o.passed() ? out.direction.z : double(o.surface);
    }
    g_sink = sink;
  });
}

double time_batch(const LensSystem& lens, const std::vector<LensRay>& rays, int repeats) {
  std::vector<LensRayBatch> batches((rays.size() + LensRayBatch::kCapacity - 1) / LensRayBatch::kCapacity);
  for (size_t i = 0; i < rays.size(); ++i) {
    LensRayBatch& b = batches[i / LensRayBatch::kCapacity];
    b.set(b.count++, rays[i]);
  }
  std::vector<LensRayBatch> work = batches;
  return time_ns_per_ray(rays.size(), repeats, [&] {
    double sink = 0;
    for (size_t k = 0; k < batches.size(); ++k) {
      LensRayBatch& b = work[k];
      b = batches[k];  // copying the inputs back is part of the cost
      lens.trace_from_film_batch(b);
      sink += b.dz[0];
    }
    g_sink = sink;
  });
}

// The surface kinds of the second table (see the header comment): the even asphere with A4
// alone, and with all of A4..A16 (1/7 um each at the rim: the same 1 um in all), for the
// cost of a longer polynomial.
struct SurfaceVariant {
  const char* name;      // for --batch-only
  const char* label;     // in the table
  SurfaceKind kind;
  bool all_terms;
};
constexpr SurfaceVariant kVariants[] = {{"sphere", "sphere", SurfaceKind::Sphere, false},
                                        {"conic", "conic", SurfaceKind::Conic, false},
                                        {"asphere", "asphere A4", SurfaceKind::EvenAsphere, false},
                                        {"asphere16", "asphere A4-A16", SurfaceKind::EvenAsphere, true}};

// The lens with every curved surface made `variant`'s kind.
LensSystem with_surface_kind(const LensPrescription& base, const SurfaceVariant& variant) {
  LensPrescription p = base;
  for (LensSurfaceSpec& s : p.surfaces) {
    if (s.radius_mm == 0 || variant.kind == SurfaceKind::Sphere) continue;
    s.conic = 1e-6;
    if (variant.kind != SurfaceKind::EvenAsphere) continue;
    const double a = 0.5 * s.aperture_diameter_mm;
    if (!variant.all_terms) s.asphere_coefficients[1] = 1e-3 / std::pow(a, 4);
    else
      for (int i = 1; i < 8; ++i) s.asphere_coefficients[size_t(i)] = (1e-3 / 7) / std::pow(a, 2 * (i + 1));
  }
  LensSystem lens(p, 10.0);
  const double film = infinity_focus_film_distance(lens);
  if (film > 0) lens.set_film_distance_mm(film);
  return lens;
}

void print_surface_kinds(const std::string& file, int n) {
  const LensPrescription base = load_lens_file(file);
  int curved = 0;
  for (const LensSurfaceSpec& s : base.surfaces) curved += s.radius_mm != 0;
  std::printf("\n# %s: its %d curved surfaces as each kind; same rays (film at the sphere lens's infinity focus)\n",
              std::filesystem::path(file).filename().string().c_str(), curved);
  std::printf("%-16s %8s %9s %9s %14s\n", "surfaces", "passed", "ns_all", "ns_batch", "batch/sphere");
  const LensSystem sphere = with_surface_kind(base, kVariants[0]);
  const std::vector<LensRay> rays = make_rays(sphere, n, 1);
  double sphere_batch = 0;
  for (const SurfaceVariant& variant : kVariants) {
    LensSystem lens = with_surface_kind(base, variant);
    lens.set_film_distance_mm(sphere.film_distance_mm());
    int passed = 0;
    for (const LensRay& r : rays) passed += lens.trace_from_film(r, nullptr).passed();
    const double all = time_scalar(lens, rays, 5);
    const double batch = time_batch(lens, rays, 5);
    if (variant.kind == SurfaceKind::Sphere) sphere_batch = batch;
    std::printf("%-16s %8.4f %9.1f %9.1f %14.2f\n", variant.label, double(passed) / n, all, batch, batch / sphere_batch);
  }
}

// --batch-only: one pass of the batch tracer, nothing timed.
int trace_batch_once(const std::string& kind_name, int n, const std::string& file) {
  const SurfaceVariant* variant = nullptr;
  for (const SurfaceVariant& v : kVariants)
    if (kind_name == v.name) variant = &v;
  if (!variant) {
    std::fprintf(stderr, "--batch-only: expected sphere, conic, asphere or asphere16, found '%s'\n", kind_name.c_str());
    return 2;
  }
  const LensPrescription base = load_lens_file(file);
  const LensSystem sphere = with_surface_kind(base, kVariants[0]);
  LensSystem lens = with_surface_kind(base, *variant);
  lens.set_film_distance_mm(sphere.film_distance_mm());
  const std::vector<LensRay> rays = make_rays(sphere, n, 1);
  int passed = 0;
  LensRayBatch batch;
  for (size_t i = 0; i < rays.size(); i += LensRayBatch::kCapacity) {
    batch.count = int(std::min<size_t>(LensRayBatch::kCapacity, rays.size() - i));
    for (int k = 0; k < batch.count; ++k) batch.set(k, rays[i + size_t(k)]);
    lens.trace_from_film_batch(batch);
    for (int k = 0; k < batch.count; ++k) passed += batch.fate[k] == RayFate::Passed;
  }
  std::printf("%s: %d of %d rays passed\n", kind_name.c_str(), passed, n);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc > 2 && std::string(argv[1]) == "--batch-only") {
    try {
      const int n = argc > 3 ? std::max(1, std::atoi(argv[3])) : 20000;
      const std::string file =
          argc > 4 ? argv[4] : (std::filesystem::path(shipped_lens_directory()) / "dgauss.dat").string();
      return trace_batch_once(argv[2], n, file);
    } catch (const InputError& e) {
      std::fprintf(stderr, "%s\n", e.what());
      return 2;
    }
  }
  const int n = argc > 1 ? std::max(1000, std::atoi(argv[1])) : 200000;
  std::vector<std::string> files;
  for (int i = 2; i < argc; ++i) files.push_back(argv[i]);
  if (files.empty()) {
    const std::filesystem::path dir = shipped_lens_directory();
    for (const auto& e : std::filesystem::recursive_directory_iterator(dir))
      if (e.is_regular_file() && (e.path().extension() == ".dat" || e.path().extension() == ".zmx"))
        files.push_back(e.path().string());
    std::sort(files.begin(), files.end());
  }
  const bool default_files = argc <= 2;
  std::printf("# %d rays per lens, 36x24 mm film at infinity focus, rear-element disk sampling, 1 thread, seed 1\n", n);
  std::printf("%-48s %4s %8s %9s %9s %9s %9s\n", "lens", "surf", "passed", "ns_all", "ns_passed", "ns_dead", "ns_batch");
  try {
    for (const std::string& f : files) {
      LensSystem lens(load_lens_file(f), 10.0);
      const double film = infinity_focus_film_distance(lens);
      if (film > 0) lens.set_film_distance_mm(film);
      const std::vector<LensRay> rays = make_rays(lens, n, 1);
      std::vector<LensRay> passed, dead;
      for (const LensRay& r : rays) (lens.trace_from_film(r, nullptr).passed() ? passed : dead).push_back(r);
      const int repeats = 5;
      const double all = time_scalar(lens, rays, repeats);
      const double ns_passed = time_scalar(lens, passed, repeats);
      const double ns_dead = time_scalar(lens, dead, repeats);
      const double batch = time_batch(lens, rays, repeats);
      std::printf("%-48s %4zu %8.4f %9.1f %9.1f %9.1f %9.1f\n",
                  std::filesystem::relative(f, shipped_lens_directory()).string().c_str(), lens.surfaces().size(),
                  double(passed.size()) / n, all, ns_passed, ns_dead, batch);
    }
    print_surface_kinds(default_files ? (std::filesystem::path(shipped_lens_directory()) / "dgauss.dat").string()
                                      : files.front(), n);
  } catch (const InputError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  }
  return 0;
}
