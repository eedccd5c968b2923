#include "pupils/exit_pupil_iris.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <numbers>

#include "core/error.h"

namespace lr {

namespace {

// The lens from its stop to the rear element, the stop without a rim: the batch tracer's
// ray leaving it starts where the ray crosses the stop plane. (The stop is flat: the medium
// in front of it changes the direction beyond, not the crossing.)
LensPrescription stop_and_behind(const LensPrescription& full) {
  LensPrescription p = full;
  p.surfaces.erase(p.surfaces.begin(), p.surfaces.begin() + full.stop_index);
  p.stop_index = 0;
  p.surfaces[0].aperture_diameter_mm = 1e12;
  return p;
}

constexpr int kBoundarySamples = 4096;  // per period 2 pi / N

struct Box {
  double x0 = 0, x1 = 0, y0 = 0, y1 = 0;
};

}  // namespace

ExitPupilSampler::IrisCarver::IrisCarver(const LensSystem& lens, const Iris& iris, int angle_bins,
                                         const ExitPupilOptions& options)
    : m_behind_stop(stop_and_behind(lens.prescription()), lens.film_distance_mm()), m_bins(angle_bins) {
  LR_CHECK(iris.has_blades() && angle_bins >= 2 && angle_bins % 2 == 0);
  // A dispersive lens behind the stop moves the crossings with the wavelength: the band's
  // ends and its middle in 1 / lambda^2 (in which an index is nearly linear: Cauchy).
  if (m_behind_stop.is_dispersive()) {
    const double a = options.wavelength_min_nm, b = options.wavelength_max_nm;
    m_wavelengths_nm = {a, 1.0 / std::sqrt(0.5 * (1.0 / (a * a) + 1.0 / (b * b))), b};
  }
  m_period = 2.0 * std::numbers::pi / iris.shape().blades;
  m_sample_rad = m_period / kBoundarySamples;
  std::vector<double> r(kBoundarySamples);
  for (int i = 0; i < kBoundarySamples; ++i) r[size_t(i)] = iris.boundary_radius_mm(iris.first_corner_rad() + i * m_sample_rad);
  double step = 0;
  for (int i = 0; i < kBoundarySamples; ++i) step = std::max(step, std::abs(r[size_t((i + 1) % kBoundarySamples)] - r[size_t(i)]));
  // Between samples the radius exceeds the larger neighbour by less than one step (it is
  // smooth there; its cusps, the corners, are at samples).
  m_slack_mm = 1.5 * step + 1e-12 * iris.outer_radius_mm();
  m_inner_mm = *std::min_element(r.begin(), r.end()) - m_slack_mm;
  m_outer_mm = iris.outer_radius_mm() + m_slack_mm;
  m_range_max.push_back(std::move(r));
  for (int len = 2; len <= kBoundarySamples; len *= 2) {
    const std::vector<double>& prev = m_range_max.back();
    std::vector<double> level(size_t(kBoundarySamples - len + 1));
    for (size_t i = 0; i < level.size(); ++i) level[i] = std::max(prev[i], prev[i + size_t(len / 2)]);
    m_range_max.push_back(std::move(level));
  }
}

double ExitPupilSampler::IrisCarver::max_radius(double a, double b) const {
  const long long first = (long long)std::floor(a / m_sample_rad), last = (long long)std::ceil(b / m_sample_rad);
  if (last - first + 1 >= kBoundarySamples) return m_outer_mm;
  auto query = [&](int l, int r) {  // inclusive, within one period
    const int level = std::bit_width(unsigned(r - l + 1)) - 1;
    return std::max(m_range_max[size_t(level)][size_t(l)], m_range_max[size_t(level)][size_t(r - (1 << level) + 1)]);
  };
  const int l = int(((first % kBoundarySamples) + kBoundarySamples) % kBoundarySamples);
  const int r = l + int(last - first);
  const double m = r < kBoundarySamples ? query(l, r) : std::max(query(l, kBoundarySamples - 1), query(0, r - kBoundarySamples));
  return m + m_slack_mm;
}

std::vector<ExitPupilSampler::Table> ExitPupilSampler::IrisCarver::carve(const Table& circle,
                                                                         std::atomic<long long>& rays) const {
  const int sets = m_bins / 2 + 1;
  if (circle.empty) return std::vector<Table>(size_t(sets), circle);
  const int cols = circle.cols, rows = circle.rows;
  // Blocks of b x b cells; the corner rows are symmetric about y = 0 (the circle table is).
  const int b = (cols % 4 == 0 && rows % 8 == 0) ? 4 : (cols % 2 == 0 && rows % 4 == 0) ? 2 : 1;
  const int ni = cols / b + 1, nj = rows / b + 1, j_axis = (nj - 1) / 2;
  // Samples s = 3 w + h: wavelength w (one for a lens that does not disperse), film radius h.
  const double hs[3] = {circle.h0, 0.5 * (circle.h0 + circle.h1), circle.h1};
  const int n_wavelengths = int(m_wavelengths_nm.size()), n_samples = 3 * n_wavelengths;
  auto at = [&](int s, int j, int i) { return (size_t(s) * size_t(nj) + size_t(j)) * size_t(ni) + size_t(i); };
  std::vector<Vec2d> crossing(size_t(n_samples * nj * ni));
  std::vector<unsigned char> reached(crossing.size(), 0);

  // Crossings at the block corners with y >= 0, mirrored below.
  LensRayBatch batch;
  size_t slot[LensRayBatch::kCapacity];
  const double rear_z = m_behind_stop.rear_z_mm();
  auto flush = [&] {
    m_behind_stop.trace_from_film_batch(batch);
    for (int k = 0; k < batch.count; ++k)
      if (batch.fate[k] == RayFate::Passed) {
        crossing[slot[k]] = {batch.ox[k], batch.oy[k]};
        reached[slot[k]] = 1;
      }
    rays += batch.count;
    batch.count = 0;
  };
  batch.count = 0;
  batch.spectral = m_behind_stop.is_dispersive();
  for (int s = 0; s < n_samples; ++s)
    for (int j = j_axis; j < nj; ++j)
      for (int i = 0; i < ni; ++i) {
        const Vec2d q{circle.x0 + double(i * b) * circle.cell_w, circle.y0 + double(j * b) * circle.cell_h};
        const Vec2d p = circle.to_rear(q, hs[s % 3]);
        const Vec3d o{hs[s % 3], 0, 0};
        slot[batch.count] = at(s, j, i);
        if (batch.spectral) batch.wavelength_nm[batch.count] = m_wavelengths_nm[size_t(s / 3)];
        batch.set(batch.count++, {o, normalize(Vec3d{p.x, p.y, rear_z} - o)});
        if (batch.count == LensRayBatch::kCapacity) flush();
      }
  if (batch.count > 0) flush();
  for (int s = 0; s < n_samples; ++s)
    for (int j = 0; j < j_axis; ++j)
      for (int i = 0; i < ni; ++i) {
        const size_t from = at(s, nj - 1 - j, i);
        crossing[at(s, j, i)] = {crossing[from].x, -crossing[from].y};
        reached[at(s, j, i)] = reached[from];
      }

  // Second difference of the crossings along a grid direction at a corner (central, else
  // one-sided); < 0 when it cannot be formed from corners that reached the stop.
  auto second_difference = [&](int s, int j, int i, int dj, int di) {
    for (const int centre_shift : {0, 1, -1}) {
      const int j0 = j + (centre_shift - 1) * dj, i0 = i + (centre_shift - 1) * di;
      const int j2 = j0 + 2 * dj, i2 = i0 + 2 * di;
      if (j0 < 0 || i0 < 0 || j2 >= nj || i2 >= ni) continue;
      const size_t a = at(s, j0, i0), m = at(s, j0 + dj, i0 + di), c = at(s, j2, i2);
      if (!reached[a] || !reached[m] || !reached[c]) continue;
      return std::hypot(crossing[a].x - 2 * crossing[m].x + crossing[c].x, crossing[a].y - 2 * crossing[m].y + crossing[c].y);
    }
    return -1.0;
  };
  // Per block: the margin that widens its cells' boxes, or < 0 to keep all its cells.
  const int bi_count = ni - 1, bj_count = nj - 1;
  std::vector<double> margin(size_t(bi_count * bj_count));
  const double eps = 1e-9 * (1.0 + m_outer_mm);
  for (int bj = 0; bj < bj_count; ++bj)
    for (int bi = 0; bi < bi_count; ++bi) {
      double dxx = 0, dyy = 0, dev = 0, dev_wavelength = 0;
      bool known = true;
      // How far a sample's middle lies from the mean of its ends (bounding, twice, the
      // crossings' departure from linear between the samples).
      auto midpoint_deviation = [&](size_t end0, size_t middle, size_t end1) {
        const Vec2d s0 = crossing[end0], s1 = crossing[middle], s2 = crossing[end1];
        return std::hypot(s1.x - 0.5 * (s0.x + s2.x), s1.y - 0.5 * (s0.y + s2.y));
      };
      for (int cj = bj; cj <= bj + 1 && known; ++cj)
        for (int ci = bi; ci <= bi + 1 && known; ++ci) {
          for (int s = 0; s < n_samples && known; ++s) {
            const double sx = second_difference(s, cj, ci, 0, 1), sy = second_difference(s, cj, ci, 1, 0);
            known = reached[at(s, cj, ci)] && sx >= 0 && sy >= 0;
            dxx = std::max(dxx, sx), dyy = std::max(dyy, sy);
          }
          if (!known) break;
          for (int w = 0; w < n_wavelengths; ++w)
            dev = std::max(dev, midpoint_deviation(at(3 * w, cj, ci), at(3 * w + 1, cj, ci), at(3 * w + 2, cj, ci)));
          if (n_wavelengths == 3)
            for (int h = 0; h < 3; ++h)
              dev_wavelength = std::max(dev_wavelength, midpoint_deviation(at(h, cj, ci), at(3 + h, cj, ci), at(6 + h, cj, ci)));
        }
      margin[size_t(bj * bi_count + bi)] =
          known ? 3.0 * (dxx + dyy) / 8.0 + 2.0 * dev + 2.0 * dev_wavelength + eps : -1.0;
    }

  // Each active cell: kept for every bin, dropped for every bin, or tested per bin with the
  // nearest distance of its crossing box to the axis and the box's angular range.
  const double bin_rad = m_period / m_bins;
  std::vector<std::vector<unsigned char>> on(size_t(sets), std::vector<unsigned char>(size_t(rows) * size_t(cols), 0));
  for (int row = 0; row < rows; ++row)
    for (int col = 0; col < cols; ++col) {
      const size_t cell = size_t(row) * size_t(cols) + size_t(col);
      if (!circle.active(row, col)) continue;
      const int bj = row / b, bi = col / b;
      const double m = margin[size_t(bj * bi_count + bi)];
      int verdict = 1;  // 1 keep, 0 drop, -1 test per bin
      double r_min = 0, angle0 = 0, angle1 = 0;
      if (m >= 0) {
        Box box{1e300, -1e300, 1e300, -1e300};
        for (int s = 0; s < n_samples; ++s) {
          const Vec2d c00 = crossing[at(s, bj, bi)], c10 = crossing[at(s, bj, bi + 1)];
          const Vec2d c01 = crossing[at(s, bj + 1, bi)], c11 = crossing[at(s, bj + 1, bi + 1)];
          for (const int dv : {0, 1})
            for (const int du : {0, 1}) {
              const double u = double(col % b + du) / b, v = double(row % b + dv) / b;
              const double x = (1 - v) * ((1 - u) * c00.x + u * c10.x) + v * ((1 - u) * c01.x + u * c11.x);
              const double y = (1 - v) * ((1 - u) * c00.y + u * c10.y) + v * ((1 - u) * c01.y + u * c11.y);
              box.x0 = std::min(box.x0, x), box.x1 = std::max(box.x1, x);
              box.y0 = std::min(box.y0, y), box.y1 = std::max(box.y1, y);
            }
        }
        box.x0 -= m, box.x1 += m, box.y0 -= m, box.y1 += m;
        const bool holds_axis = box.x0 <= 0 && box.x1 >= 0 && box.y0 <= 0 && box.y1 >= 0;
        const double nx = std::clamp(0.0, box.x0, box.x1), ny = std::clamp(0.0, box.y0, box.y1);
        const double fx = std::max(std::abs(box.x0), std::abs(box.x1)), fy = std::max(std::abs(box.y0), std::abs(box.y1));
        r_min = std::hypot(nx, ny);
        if (holds_axis || std::hypot(fx, fy) <= m_inner_mm) {
          verdict = 1;
        } else if (r_min > m_outer_mm) {
          verdict = 0;
        } else {
          verdict = -1;
          const double cx = 0.5 * (box.x0 + box.x1), cy = 0.5 * (box.y0 + box.y1), centre = std::atan2(cy, cx);
          double lo = 0, hi = 0;
          for (const double x : {box.x0, box.x1})
            for (const double y : {box.y0, box.y1}) {
              const double d = std::atan2(cx * y - cy * x, cx * x + cy * y);
              lo = std::min(lo, d), hi = std::max(hi, d);
            }
          angle0 = centre + lo, angle1 = centre + hi;
        }
      }
      for (int k = 0; k < sets; ++k) {
        // Corners at gamma in [(k - 1/2), (k + 1/2)] bins: boundary radius r_0(angle - gamma).
        const bool keep = verdict == 1 || (verdict == -1 && r_min <= max_radius(angle0 - (k + 0.5) * bin_rad,
                                                                               angle1 - (k - 0.5) * bin_rad));
        on[size_t(k)][cell] = keep;
      }
    }

  std::vector<Table> out(static_cast<size_t>(sets));
  for (int k = 0; k < sets; ++k) {
    Table& t = out[size_t(k)];
    t.h0 = circle.h0, t.h1 = circle.h1;
    t.shift_mm = circle.shift_mm, t.shift_per_mm = circle.shift_per_mm;
    t.scale_x_per_mm = circle.scale_x_per_mm, t.scale_y_per_mm = circle.scale_y_per_mm;
    t.x0 = circle.x0, t.y0 = circle.y0, t.cell_w = circle.cell_w, t.cell_h = circle.cell_h;
    t.cols = cols, t.rows = rows;
    set_active_cells(t, on[size_t(k)]);
  }
  return out;
}

}  // namespace lr
