// Test helper of the Python module's tests: `python_test_trace LENS FILM_MM APERTURE_MM IN OUT`
// opens the lens as the lens tools do (0: infinity focus, fully open), reads N rays from IN
// (6 float64 each: origin, direction) and writes to OUT, per ray, 9 float64 from the 64-ray
// batch tracer (outgoing origin and direction, fate, surface, transmission) and the same 9
// from the scalar tracer (LensSystem::trace_from_film).
#include <algorithm>
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "app/lens_tool_options.h"

namespace {

void append(std::vector<double>& out, const lr::LensRay& ray, const lr::TraceOutcome& t) {
  out.insert(out.end(), {ray.origin.x, ray.origin.y, ray.origin.z, ray.direction.x, ray.direction.y, ray.direction.z,
                         double(t.fate), double(t.surface), t.transmission});
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 6) {
    std::fprintf(stderr, "usage: python_test_trace LENS FILM_MM APERTURE_MM IN OUT\n");
    return 2;
  }
  try {
    lr::LensToolOptions options;
    options.lens = argv[1];
    options.film_mm = std::stod(argv[2]);
    options.aperture_mm = std::stod(argv[3]);
    const lr::LensSystem lens = lr::open_lens_for_tool(options, lr::InfinityFocus::IfReal);
    std::FILE* in = std::fopen(argv[4], "rb");
    if (!in) return 1;
    std::vector<double> rays;
    double v[6];
    while (std::fread(v, sizeof(double), 6, in) == 6) rays.insert(rays.end(), v, v + 6);
    std::fclose(in);
    const size_t n = rays.size() / 6;
    std::vector<double> batch_out, scalar_out;
    lr::LensRayBatch batch;
    for (size_t first = 0; first < n; first += lr::LensRayBatch::kCapacity) {
      batch.count = int(std::min<size_t>(lr::LensRayBatch::kCapacity, n - first));
      for (int k = 0; k < batch.count; ++k) {
        const double* r = &rays[6 * (first + size_t(k))];
        batch.set(k, {{r[0], r[1], r[2]}, {r[3], r[4], r[5]}});
      }
      lens.trace_from_film_batch(batch);
      for (int k = 0; k < batch.count; ++k)
        append(batch_out, batch.ray(k), {batch.fate[k], batch.surface[k], batch.transmission[k]});
    }
    for (size_t i = 0; i < n; ++i) {
      const double* r = &rays[6 * i];
      lr::LensRay out{};
      const lr::TraceOutcome t = lens.trace_from_film({{r[0], r[1], r[2]}, {r[3], r[4], r[5]}}, &out);
      append(scalar_out, out, t);
    }
    std::FILE* f = std::fopen(argv[5], "wb");
    if (!f) return 1;
    for (size_t i = 0; i < n; ++i) {
      std::fwrite(&batch_out[9 * i], sizeof(double), 9, f);
      std::fwrite(&scalar_out[9 * i], sizeof(double), 9, f);
    }
    return std::fclose(f) == 0 ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "python_test_trace: %s\n", e.what());
    return 1;
  }
}
