#include "pupils/exit_pupil_build.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace lr {

namespace {

// Where the ray from film point (h, 0, 0) toward rear-plane point q crosses the stop plane,
// whether or not the stop (at its current size) lets it through; nullopt if it dies before.
std::optional<Vec2d> stop_crossing_mm(const LensSystem& lens, double h, Vec2d q, std::vector<LensHit>& path) {
  const Vec3d origin{h, 0, 0};
  const LensRay in{origin, normalize(Vec3d{q.x, q.y, lens.rear_z_mm()} - origin)};
  path.clear();
  LensRay out;
  lens.trace_from_film(in, &out, &path);
  for (const LensHit& hit : path)
    if (hit.surface == lens.stop_index() && (hit.fate == RayFate::Passed || hit.fate == RayFate::BlockedByStop))
      return Vec2d{hit.point.x, hit.point.y};
  return std::nullopt;
}

}  // namespace

// A dispersive lens's tables must hold at every wavelength of their band: trial rays carry
// wavelengths spread evenly over it (the golden-ratio additive sequence,
// so that any run of consecutive trials covers the range), and a cell passes if light of
// some wavelength passes there. `counter` numbers the trials; a lens that does not disperse
// traces as before.
void spread_trial_wavelengths(const LensSystem& lens, const ExitPupilOptions& options, LensRayBatch& batch,
                              uint64_t& counter) {
  batch.spectral = lens.is_dispersive();
  if (!batch.spectral) return;
  constexpr double golden = 0.6180339887498949;
  for (int j = 0; j < batch.count; ++j) {
    const double u = std::fmod(0.5 + golden * double(counter++), 1.0);
    batch.wavelength_nm[j] = options.wavelength_min_nm + (options.wavelength_max_nm - options.wavelength_min_nm) * u;
  }
}

std::optional<double> find_chief_ray_rear_x_mm(const LensSystem& lens, double film_radius_mm) {
  const double r = rear_sampling_radius_mm(lens, film_radius_mm);
  constexpr int n_scan = 129;
  std::vector<LensHit> path;
  auto f = [&](double x) -> std::optional<double> {
    const auto s = stop_crossing_mm(lens, film_radius_mm, {x, 0}, path);
    return s ? std::optional<double>(s->x) : std::nullopt;
  };
  std::optional<double> prev;
  double prev_x = 0;
  for (int i = 0; i < n_scan; ++i) {
    const double x = -r + 2.0 * r * i / (n_scan - 1);
    const auto s = f(x);
    if (s && *s == 0.0) return x;
    if (s && prev && (*s > 0.0) != (*prev > 0.0)) {
      // The stop crossing is continuous between two rays that both reach the stop: bisect.
      double lo = prev_x, hi = x, f_lo = *prev;
      for (int it = 0; it < 60; ++it) {
        const double mid = 0.5 * (lo + hi);
        const auto f_mid = f(mid);
        if (!f_mid) return std::nullopt;
        if ((*f_mid > 0.0) == (f_lo > 0.0)) {
          lo = mid;
          f_lo = *f_mid;
        } else {
          hi = mid;
        }
      }
      return 0.5 * (lo + hi);
    }
    prev = s;
    prev_x = x;
  }
  return std::nullopt;
}

void ExitPupilSampler::TableBuilder::Rect::include(double x, double y) {
  if (!valid) {
    x0 = x1 = x;
    y1 = std::abs(y);
    valid = true;
  } else {
    x0 = std::min(x0, x);
    x1 = std::max(x1, x);
    y1 = std::max(y1, std::abs(y));
  }
}

ExitPupilSampler::TableBuilder::TableBuilder(const LensSystem& lens, double h0, double h1,
                                             const std::optional<double>& chief0, const std::optional<double>& chief1,
                                             uint64_t seed, const ExitPupilOptions& options)
    : m_lens(lens),
      m_options(options),
      m_h0(h0),
      m_h1(h1),
      m_chief0(chief0),
      m_chief1(chief1),
      m_grid(options.grid),
      m_rays_per_cell(options.rays_per_cell),
      m_rear_z_mm(lens.rear_z_mm()),
      m_rng(seed, 0x5eed00e1ULL) {
  m_table.h0 = h0;
  m_table.h1 = h1;
  // The pupil moves with the film radius about as the chief ray does, so the table is
  // stored relative to the chief crossing interpolated linearly across its interval (the
  // union over the interval stays tight).
  if (chief0 && chief1) {
    m_table.shift_mm = *chief0;
    m_table.shift_per_mm = (*chief1 - *chief0) / (h1 - h0);
  }
  m_s_abs = rear_sampling_radius_mm(lens, h1);
  m_lo = -m_s_abs - std::max(m_table.shift_mm, m_table.shift_at(h1));
  m_hi = m_s_abs - std::min(m_table.shift_mm, m_table.shift_at(h1));
  m_y_lim = m_s_abs;
}

ExitPupilSampler::Table ExitPupilSampler::TableBuilder::build(const Seeds* inherited, Seeds* seeds_out, int dilation) {
  search_coarse(inherited);
  if (m_coarse_passed < 16) bound_stop_preimage();
  if (!m_box.valid) return m_table;
  m_box.x0 = std::max(m_box.x0, m_lo);
  m_box.x1 = std::min(m_box.x1, m_hi);
  m_box.y1 = std::min(m_box.y1, m_s_abs);
  run_mid_stage(m_box);
  if (m_mid_found) change_frame_if_loose();
  trace_fine_grid();
  fill_cells(dilation);
  if (seeds_out)
    for (const auto& [q, h] : m_fine_seeds.empty() ? m_seeds : m_fine_seeds)
      seeds_out->push_back({m_table.to_rear(q, h), h});
  return std::move(m_table);
}

template <class OnPass>
void ExitPupilSampler::TableBuilder::run(OnPass&& on_pass) {
  for (size_t first = 0; first < m_trials.size(); first += LensRayBatch::kCapacity) {
    const int n = int(std::min<size_t>(LensRayBatch::kCapacity, m_trials.size() - first));
    m_batch.count = n;
    for (int j = 0; j < n; ++j) {
      Trial& t = m_trials[first + size_t(j)];
      const Vec2d q = t.q;
      // The film radius: uniform over the interval for a third of the trials, and for the
      // others at distances from one end spread evenly in log scale down to 1 / 4096 of
      // the interval. Parts of the union that only the pupils at (or very near) an end
      // reach, as at the start of the interval holding the rim of an image circle where
      // the pupil shrinks to nothing, would otherwise get too few trials (missed light:
      // bias).
      const double u = m_rng.next_double();
      const int mode = int((first + size_t(j)) % 3);
      const double t_end = std::exp2(-12.0 * u);
      const double h = t.h = mode == 0   ? m_h0 + (m_h1 - m_h0) * u
                             : mode == 1 ? m_h0 + (m_h1 - m_h0) * t_end
                                         : m_h1 - (m_h1 - m_h0) * t_end;
      const Vec3d o{h, 0, 0};
      const Vec2d p = m_table.to_rear(q, h);
      m_batch.set(j, {o, normalize(Vec3d{p.x, p.y, m_rear_z_mm} - o)});
    }
    spread_trial_wavelengths(m_lens, m_options, m_batch, m_wavelength_counter);
    m_lens.trace_from_film_batch(m_batch);
    for (int j = 0; j < n; ++j)
      if (m_batch.fate[j] == RayFate::Passed) on_pass(m_trials[first + size_t(j)]);
  }
  m_rays += (long long)m_trials.size();
  m_trials.clear();
}

// Region growing on a grid whose cells are indexed row * cols + col: every inactive cell
// next to an active one gets k more trial rays and joins (spreading the search) if one
// passes. This follows the thin cusps of cat's-eye pupils that sparse passes miss. Rows
// below first_row are mirrored onto the traced half (the fine grid spans y < 0 too).
template <class IsActive, class Activate, class RandomPoint>
void ExitPupilSampler::TableBuilder::grow(int cols, int rows, int first_row, IsActive&& is_active, Activate&& activate,
                                          RandomPoint&& random_point, int k) {
  std::vector<unsigned char> queued(size_t(cols) * size_t(rows), 0);
  std::vector<int> frontier, next;
  auto push_neighbours = [&](int row, int col, std::vector<int>& out) {
    for (int dr = -1; dr <= 1; ++dr)
      for (int dc = -1; dc <= 1; ++dc) {
        int r2 = row + dr;
        const int c2 = col + dc;
        if (r2 < first_row) r2 = first_row == 0 ? -1 : rows - 1 - r2;
        if (r2 < 0 || r2 >= rows || c2 < 0 || c2 >= cols) continue;
        const int idx = r2 * cols + c2;
        if (is_active(idx) || queued[size_t(idx)]) continue;
        queued[size_t(idx)] = 1;
        out.push_back(idx);
      }
  };
  for (int row = first_row; row < rows; ++row)
    for (int col = 0; col < cols; ++col)
      if (is_active(row * cols + col)) push_neighbours(row, col, frontier);
  while (!frontier.empty()) {
    for (const int idx : frontier)
      for (int j = 0; j < k; ++j) m_trials.push_back({random_point(idx % cols, idx / cols), idx});
    run([&](const Trial& t) {
      if (is_active(t.cell)) return;
      activate(t);
      push_neighbours(t.cell / cols, t.cell % cols, next);
    });
    frontier.swap(next);
    next.clear();
  }
}

void ExitPupilSampler::TableBuilder::keep_seed(const Trial& t, Seeds& out) {
  if (out.size() < kMaxSeeds) out.push_back({t.q, t.h});
}

// 1) Coarse search of the half box of all crossings (y >= 0; the pupil is symmetric).
void ExitPupilSampler::TableBuilder::search_coarse(const Seeds* inherited) {
  constexpr int coarse_x = 24, coarse_y = 12, k_coarse = 2;
  const double cell_x = (m_hi - m_lo) / coarse_x, cell_y = m_s_abs / coarse_y;
  for (int row = 0; row < coarse_y; ++row)
    for (int col = 0; col < coarse_x; ++col)
      for (int k = 0; k < k_coarse; ++k)
        m_trials.push_back({{m_lo + (col + m_rng.next_double()) * cell_x, (row + m_rng.next_double()) * cell_y}, 0});
  run([&](const Trial& t) {
    m_box.include(t.q.x, t.q.y);
    ++m_coarse_passed;
    keep_seed(t, m_seeds);
  });
  // A pupil far smaller than the coarse cells (near the rim of an image circle) is found
  // by the coarse trials only by chance; the parent table's passing points find it.
  if (inherited)
    for (const auto& [p, h] : *inherited) {
      if (h < m_h0 || h > m_h1) continue;
      const Vec2d q = m_table.from_rear(p, h);
      m_box.include(q.x, q.y);
      ++m_coarse_passed;
      if (m_seeds.size() < kMaxSeeds) m_seeds.push_back({q, h});
    }
  if (m_box.valid) {
    // Coarse cells near a detected one may pass light that their few trials missed (thin
    // cusps of cat's-eye pupils): two cells of margin.
    m_box.x0 -= 2 * cell_x;
    m_box.x1 += 2 * cell_x;
    m_box.y1 += 2 * cell_y;
  }
}

// Small stops pass light through regions the coarse trials can miss: bound the preimage
// of the stop disc around the chief ray by its linearisation (an ellipse with semi-axes
// r_stop / |ds/dq|), doubled for the curvature of the map.
void ExitPupilSampler::TableBuilder::bound_stop_preimage() {
  std::vector<LensHit> path;
  const double r_stop = 0.5 * m_lens.stop_diameter_mm();
  for (const int end : {0, 1}) {
    const auto& xc = end ? m_chief1 : m_chief0;
    if (!xc) continue;
    const double h = end ? m_h1 : m_h0;
    const double eps = 1e-4 * m_s_abs;
    m_rays += 3;
    const auto sx_plus = stop_crossing_mm(m_lens, h, {*xc + eps, 0}, path);
    const auto sx_minus = stop_crossing_mm(m_lens, h, {*xc - eps, 0}, path);
    const auto sy = stop_crossing_mm(m_lens, h, {*xc, eps}, path);
    if (!sx_plus || !sx_minus || !sy) continue;
    const double ex = 2.0 * r_stop / std::max(std::abs(sx_plus->x - sx_minus->x) / (2 * eps), 1e-9);
    const double ey = 2.0 * r_stop / std::max(std::abs(sy->y) / eps, 1e-9);
    const double local = *xc - m_table.shift_at(h);
    m_box.include(local - ex, ey);
    m_box.include(local + ex, ey);
  }
}

// 2) Classify a 32 x 16 grid over the box (y >= 0) by kMid trial rays per cell (count of
//    passing rays), grow it, and take the tight box of passing points. Repeated over that
//    tight box while the passing points fill less than half of the grid's box in x or y: a
//    pupil thinner than a mid cell (the sliver at the rim of a fisheye's image circle)
//    would otherwise span few fine cells, and the one-cell dilation below would dominate
//    its area.
void ExitPupilSampler::TableBuilder::run_mid_stage(const Rect& start) {
  constexpr int k_grow_mid = 8, max_mid_passes = 4;
  m_mid_box = start;
  m_mid_found = false;
  for (int mid_pass = 0; mid_pass < max_mid_passes; ++mid_pass) {
    const double pw = (m_mid_box.x1 - m_mid_box.x0) / kMidX, ph = m_mid_box.y1 / kMidY;
    std::vector<int> count(size_t(kMidX) * kMidY, 0);
    auto point = [&](int col, int row) {
      return Vec2d{m_mid_box.x0 + (col + m_rng.next_double()) * pw, (row + m_rng.next_double()) * ph};
    };
    Rect found;
    Seeds next_seeds;
    for (int row = 0; row < kMidY; ++row)
      for (int col = 0; col < kMidX; ++col)
        for (int k = 0; k < kMid; ++k) m_trials.push_back({point(col, row), row * kMidX + col});
    run([&](const Trial& t) {
      ++count[size_t(t.cell)];
      found.include(t.q.x, t.q.y);
      keep_seed(t, next_seeds);
    });
    // The previous stage's passing points mark their cells partial (never full: that
    // takes kMid passing trials of this stage).
    for (const auto& [q, h] : m_seeds) {
      const double gx = (q.x - m_mid_box.x0) / pw, gy = std::abs(q.y) / ph;
      if (!(gx >= 0 && gx < kMidX && gy < kMidY)) continue;
      int& n = count[size_t(gy) * kMidX + size_t(gx)];
      n = std::max(n, 1);
      found.include(q.x, q.y);
      if (next_seeds.size() < kMaxSeeds) next_seeds.push_back({q, h});
    }
    grow(
        kMidX, kMidY, 0, [&](int idx) { return count[size_t(idx)] > 0; },
        [&](const Trial& t) {
          count[size_t(t.cell)] = 1;  // partial: traced finely below
          found.include(t.q.x, t.q.y);
          keep_seed(t, next_seeds);
        },
        point, k_grow_mid);
    m_seeds.swap(next_seeds);
    if (!found.valid) {
      if (mid_pass > 0) break;  // keep the previous pass (it found light in this box)
      m_tight = m_mid_box;      // the stop-preimage bound found nothing either: search it finely
      m_mid_w = pw, m_mid_h = ph;
      m_mid_count = std::move(count);
      break;
    }
    m_mid_found = true;
    m_mid_w = pw, m_mid_h = ph;
    m_mid_count = std::move(count);
    const bool thin = found.x1 - found.x0 < 0.5 * (m_mid_box.x1 - m_mid_box.x0) || found.y1 < 0.5 * m_mid_box.y1;
    // Two cells of margin: room for the fine region growing to follow thin cusps.
    m_tight.x0 = std::max(m_mid_box.x0, found.x0 - 2 * m_mid_w);
    m_tight.x1 = std::min(m_mid_box.x1, found.x1 + 2 * m_mid_w);
    m_tight.y1 = std::min(m_mid_box.y1, found.y1 + 2 * m_mid_h);
    m_tight.valid = true;
    if (!thin || mid_pass + 1 == max_mid_passes) break;
    m_mid_box = m_tight;
  }
}

// 2b) Where the pupil's extent changes across the interval faster than the chief ray moves
//     (one edge of a sliver sweeps while the other stays), the union over the interval is
//     much larger than the pupil at any one radius. Measure the extent at both ends (rays
//     from exactly h0 and h1, uniform over the tight box), and if the union is more than 8%
//     wider or taller than the larger end, map both ends' extents onto each other
//     (Table::to_rear) and redo the mid stage in that frame.
void ExitPupilSampler::TableBuilder::change_frame_if_loose() {
  const double h0 = m_h0, h1 = m_h1;
  constexpr int k_end = 2048;
  Rect ends[2];
  int end_passed[2] = {0, 0};
  for (const int e : {0, 1}) {
    const double h = e ? h1 : h0;
    const Vec3d o{h, 0, 0};
    for (int first = 0; first < k_end; first += LensRayBatch::kCapacity) {
      Vec2d p[LensRayBatch::kCapacity];
      m_batch.count = LensRayBatch::kCapacity;
      for (int j = 0; j < m_batch.count; ++j) {
        p[j] = m_table.to_rear(
            {m_tight.x0 + (m_tight.x1 - m_tight.x0) * m_rng.next_double(), m_tight.y1 * m_rng.next_double()}, h);
        m_batch.set(j, {o, normalize(Vec3d{p[j].x, p[j].y, m_rear_z_mm} - o)});
      }
      spread_trial_wavelengths(m_lens, m_options, m_batch, m_wavelength_counter);
      m_lens.trace_from_film_batch(m_batch);
      for (int j = 0; j < m_batch.count; ++j)
        if (m_batch.fate[j] == RayFate::Passed) {
          ends[e].include(p[j].x, p[j].y);
          ++end_passed[e];
        }
    }
    m_rays += k_end;
  }
  if (end_passed[0] < 32 || end_passed[1] < 32) return;
  // Extents in the current frame (union) and of each end (absolute).
  const double u0 = std::min(ends[0].x0 - m_table.shift_at(h0), ends[1].x0 - m_table.shift_at(h1));
  const double u1 = std::max(ends[0].x1 - m_table.shift_at(h0), ends[1].x1 - m_table.shift_at(h1));
  const double w0 = ends[0].x1 - ends[0].x0, w1 = ends[1].x1 - ends[1].x0;
  const double y0 = ends[0].y1, y1 = ends[1].y1;
  const bool loose = u1 - u0 > 1.03 * std::max(w0, w1) || std::max(y0, y1) > 1.03 * std::min(y0, y1);
  if (!(loose && w0 > 0 && w1 > 0 && y0 > 0 && y1 > 0)) return;
  Table frame = m_table;
  frame.shift_mm = ends[0].x0;
  frame.shift_per_mm = (ends[1].x0 - ends[0].x0) / (h1 - h0);
  frame.scale_x_per_mm = (w1 / w0 - 1.0) / (h1 - h0);
  frame.scale_y_per_mm = (y1 / y0 - 1.0) / (h1 - h0);
  // A box in the old frame, in the new one: at fixed h the map between them is affine and
  // its coefficients are ratios of linear functions of h (monotonic), so the corners at
  // both ends bound it.
  auto convert = [&](double x0, double x1, double ymax) {
    Rect r;
    for (const double h : {h0, h1})
      for (const double x : {x0, x1}) {
        const Vec2d q = frame.from_rear(m_table.to_rear({x, ymax}, h), h);
        r.include(q.x, q.y);
      }
    return r;
  };
  const Rect limits = convert(m_lo, m_hi, m_y_lim);
  const Rect start = convert(m_mid_box.x0, m_mid_box.x1, m_mid_box.y1);
  for (auto& [q, h] : m_seeds) q = frame.from_rear(m_table.to_rear(q, h), h);
  m_table = frame;
  m_lo = limits.x0, m_hi = limits.x1, m_y_lim = limits.y1;
  run_mid_stage(start);
}

// State of the 3 x 3 neighbourhood of each mid cell: +1 all full, -1 all empty (cells
// outside the box count as empty), 0 mixed.
std::vector<signed char> ExitPupilSampler::TableBuilder::classify_mid_neighbourhoods() const {
  std::vector<signed char> mid_state(m_mid_count.size());
  for (int r = 0; r < kMidY; ++r)
    for (int c = 0; c < kMidX; ++c) {
      bool all_full = true, all_empty = true;
      for (int dr = -1; dr <= 1; ++dr)
        for (int dc = -1; dc <= 1; ++dc) {
          // Row -1 mirrors row 0 (the box is symmetric about y = 0).
          const int r2 = r + dr < 0 ? 0 : r + dr, c2 = c + dc;
          const int n = (r2 < kMidY && c2 >= 0 && c2 < kMidX) ? m_mid_count[size_t(r2) * kMidX + c2] : 0;
          all_full = all_full && n == kMid;
          all_empty = all_empty && n == 0;
        }
      mid_state[size_t(r) * kMidX + c] = all_full ? 1 : (all_empty ? -1 : 0);
    }
  return mid_state;
}

// 3) Fine grid over the tight box (rows y >= 0 traced, mirrored): cells deep inside the
//    pupil pass, cells far outside do not, the rest are traced; then grown. Where passing
//    cells reach an edge of the box that is not the bound of all crossings (lo, hi, y_lim),
//    the pupil may go on beyond it: that edge moves out by a quarter of the box and the
//    grid is traced again.
void ExitPupilSampler::TableBuilder::trace_fine_grid() {
  const int grid = m_grid;
  const std::vector<signed char> mid_state = classify_mid_neighbourhoods();
  // The neighbourhood state of the mid cell containing q (0 outside the mid grid's box).
  auto neighbourhood = [&](Vec2d q) {
    const double gx = (q.x - m_mid_box.x0) / m_mid_w, gy = std::abs(q.y) / m_mid_h;
    if (!(gx >= 0 && gx < kMidX && gy < kMidY)) return 0;
    return int(mid_state[size_t(gy) * kMidX + size_t(gx)]);
  };
  m_pass.assign(size_t(grid) * size_t(grid), 0);
  long long fine_passed = 0;
  for (int attempt = 0;; ++attempt) {
    m_fine_seeds.clear();
    fine_passed = 0;
    const double cw = m_cell_w = (m_tight.x1 - m_tight.x0) / grid;
    const double ch = m_cell_h = 2.0 * m_tight.y1 / grid;
    std::fill(m_pass.begin(), m_pass.end(), 0);
    auto fine_point = [&](int col, int row) {
      return Vec2d{m_tight.x0 + (col + m_rng.next_double()) * cw, -m_tight.y1 + (row + m_rng.next_double()) * ch};
    };
    auto activate_fine = [&](const Trial& t) {
      const int row = t.cell / grid, col = t.cell % grid;
      m_pass[size_t(t.cell)] = m_pass[size_t(grid - 1 - row) * grid + col] = 1;
    };
    auto fine_pass = [&](const Trial& t) {
      activate_fine(t);
      if (m_fine_seeds.size() < kMaxSeeds) {
        m_fine_seeds.push_back({t.q, t.h});
      } else if (const uint64_t j = m_rng.next_u32() % uint64_t(fine_passed + 1); j < kMaxSeeds) {
        m_fine_seeds[size_t(j)] = {t.q, t.h};
      }
      ++fine_passed;
    };
    for (int row = grid / 2; row < grid; ++row)
      for (int col = 0; col < grid; ++col) {
        const Vec2d centre{m_tight.x0 + (col + 0.5) * cw, -m_tight.y1 + (row + 0.5) * ch};
        const int state = m_mid_found ? neighbourhood(centre) : 0;
        if (state == 1) activate_fine({centre, row * grid + col});
        if (state != 0) continue;
        for (int k = 0; k < m_rays_per_cell; ++k) m_trials.push_back({fine_point(col, row), row * grid + col});
      }
    run(fine_pass);
    constexpr int k_grow = 8;
    grow(
        grid, grid, grid / 2, [&](int idx) { return m_pass[size_t(idx)] != 0; }, fine_pass, fine_point, k_grow);
    bool left = false, right = false, top = false;
    for (int i = 0; i < grid; ++i) {
      left = left || m_pass[size_t(i) * grid];
      right = right || m_pass[size_t(i) * grid + grid - 1];
      top = top || m_pass[size_t(grid - 1) * grid + size_t(i)];
    }
    left = left && m_tight.x0 > m_lo;
    right = right && m_tight.x1 < m_hi;
    top = top && m_tight.y1 < m_y_lim;
    if (!(left || right || top) || attempt == 3) break;
    const double grow_x = 0.25 * (m_tight.x1 - m_tight.x0), grow_y = 0.25 * m_tight.y1;
    if (left) m_tight.x0 = std::max(m_lo, m_tight.x0 - grow_x);
    if (right) m_tight.x1 = std::min(m_hi, m_tight.x1 + grow_x);
    if (top) m_tight.y1 = std::min(m_y_lim, m_tight.y1 + grow_y);
  }
}

// 4) Dilate by `dilation` cells (one, except at the rim of an image circle: see
//    IntervalSplitter::settle) so that boundary cells whose passing part the trials missed
//    are still sampled; then the grid's place and the warp over the active cells.
void ExitPupilSampler::TableBuilder::fill_cells(int dilation) {
  const int grid = m_grid;
  Table& table = m_table;
  table.cols = table.rows = grid;
  // The (2 dilation + 1)^2 dilation as two passes: along rows, then along columns.
  std::vector<unsigned char> row_dilated(m_pass.size(), 0), on(m_pass.size(), 0);
  for (int row = 0; row < grid; ++row)
    for (int col = 0; col < grid; ++col) {
      const size_t i = size_t(row) * size_t(grid) + size_t(col);
      for (int c = std::max(0, col - dilation); c <= std::min(grid - 1, col + dilation) && !row_dilated[i]; ++c)
        row_dilated[i] = m_pass[size_t(row) * size_t(grid) + size_t(c)];
    }
  bool any = false;
  for (int row = 0; row < grid; ++row)
    for (int col = 0; col < grid; ++col) {
      unsigned char& o = on[size_t(row) * size_t(grid) + size_t(col)];
      for (int r = std::max(0, row - dilation); r <= std::min(grid - 1, row + dilation) && !o; ++r)
        o = row_dilated[size_t(r) * size_t(grid) + size_t(col)];
      any = any || o;
    }
  // A table without active cells stays empty (and without a grid place).
  if (any) {
    table.x0 = m_tight.x0;
    table.y0 = -m_tight.y1;
    table.cell_w = m_cell_w;
    table.cell_h = m_cell_h;
  }
  set_active_cells(table, on);
}

void ExitPupilSampler::set_active_cells(Table& table, const std::vector<unsigned char>& on) {
  const int rows = table.rows, cols = table.cols;
  table.active_bits.assign((size_t(rows) * size_t(cols) + 63) / 64, 0);
  table.row_info.assign(size_t(rows), {});
  table.columns.clear();
  for (int row = 0; row < rows; ++row) {
    Table::Row& info = table.row_info[size_t(row)];
    info.begin = uint32_t(table.columns.size());
    for (int col = 0; col < cols; ++col) {
      const size_t i = size_t(row) * size_t(cols) + size_t(col);
      if (!on[i]) continue;
      table.active_bits[i >> 6] |= uint64_t(1) << (i & 63);
      if (info.count == 0) info.first_col = uint8_t(col);
      info.contiguous = info.contiguous && col == info.first_col + int(info.count);
      table.columns.push_back(uint8_t(col));
      ++info.count;
    }
    info.inv_count = info.count ? 1.0 / info.count : 0.0;
  }
  table.active_count = uint32_t(table.columns.size());
  table.guide.clear();
  table.empty = table.active_count == 0;
  if (table.empty) {
    table.area_mm2 = table.inv_area_mm2 = 0;
    return;
  }
  // The guide of the warp (Table) and the uniform density over the active cells.
  table.guide.resize(Table::kGuide);
  for (int g = 0, row = 0; g < Table::kGuide; ++g) {
    const uint32_t k = uint32_t(double(g) / Table::kGuide * table.active_count);
    while (table.row_info[size_t(row)].begin + table.row_info[size_t(row)].count <= k) ++row;
    table.guide[size_t(g)] = uint8_t(row);
  }
  table.area_mm2 = double(table.active_count) * table.cell_w * table.cell_h;
  table.inv_area_mm2 = 1.0 / table.area_mm2;
}

ExitPupilSampler::IntervalSplitter::IntervalSplitter(const LensSystem& lens, const ExitPupilSampler& sampler,
                                                     const ExitPupilOptions& options)
    : m_lens(lens), m_sampler(sampler), m_options(options), m_fine_count(options.radial_tables << kMaxSplits) {}

double ExitPupilSampler::IntervalSplitter::edge_mm(int edge) const {
  return m_sampler.radius_for_v(double(edge) / m_fine_count);
}

double ExitPupilSampler::radius_for_v(double v) const {
  // The inverse of f: the root in [0, 1] of a u^2 + (1 - a) u - v = 0.
  constexpr double a = kTableWarp;
  const double u = v >= 1.0 ? 1.0 : 2.0 * v / ((1.0 - a) + std::sqrt((1.0 - a) * (1.0 - a) + 4.0 * a * v));
  return u * m_max_radius_mm;
}

ExitPupilSampler::Table ExitPupilSampler::IntervalSplitter::build_table(double h0, double h1, const Interval& interval,
                                                                        uint64_t seed, const Seeds* inherited,
                                                                        Seeds* seeds_out, int dilation) {
  TableBuilder builder(m_lens, h0, h1, interval.chief0, interval.chief1, seed, m_options);
  Table table = builder.build(inherited, seeds_out, dilation);
  m_trial_rays += builder.rays();
  return table;
}

// Fraction of rays drawn from the table that pass, at the worst of `points` film radii
// spread evenly over its interval, ends included (next to the rim of an image circle the
// inside of an interval can waste more than either end), from `batches` x 64 rays each.
double ExitPupilSampler::IntervalSplitter::end_survival(const Table& table, double h0, double h1, int points,
                                                        int batches) {
  Pcg32 rng(17, 0x5eed00e2ULL);
  LensRayBatch batch;
  uint64_t wavelength_counter = 0;
  double worst = 1.0;
  for (int i = 0; i < points; ++i) {
    const double h = h0 + (h1 - h0) * i / (points - 1);
    int passed = 0;
    for (int k = 0; k < batches; ++k) {
      batch.count = LensRayBatch::kCapacity;
      for (int j = 0; j < batch.count; ++j) {
        const Vec2d q = sample_in_table(table, h, {rng.next_double(), rng.next_double()});
        const Vec3d o{h, 0, 0};
        batch.set(j, {o, normalize(Vec3d{q.x, q.y, m_lens.rear_z_mm()} - o)});
      }
      spread_trial_wavelengths(m_lens, m_options, batch, wavelength_counter);
      m_lens.trace_from_film_batch(batch);
      for (int j = 0; j < batch.count; ++j) passed += batch.fate[j] == RayFate::Passed;
    }
    worst = std::min(worst, double(passed) / (batches * LensRayBatch::kCapacity));
    m_trial_rays += batches * LensRayBatch::kCapacity;
  }
  return worst;
}

// Up to 256 passing rays (rear-plane point, film radius) among 4096 drawn from `table` at
// film radii in [h0, h1]: half uniform, half at distances from h0 spread evenly in log
// scale down to 1 / 4096 of the interval (in the interval that holds the rim of an image
// circle, light passes only between h0 and the rim, which may be very close to h0).
ExitPupilSampler::Seeds ExitPupilSampler::IntervalSplitter::passing_draws(const Table& table, double h0, double h1,
                                                                          uint64_t seed) {
  constexpr int kBatches = 64;
  constexpr size_t kMaxDrawn = 256;
  Pcg32 rng(seed, 0x5eed00e3ULL);
  LensRayBatch batch;
  uint64_t wavelength_counter = 0;
  Seeds drawn;
  double h[LensRayBatch::kCapacity];
  Vec2d q[LensRayBatch::kCapacity];
  for (int k = 0; k < kBatches && drawn.size() < kMaxDrawn; ++k) {
    batch.count = LensRayBatch::kCapacity;
    for (int j = 0; j < batch.count; ++j) {
      const double u = rng.next_double();
      h[j] = h0 + (h1 - h0) * (j % 2 ? u : std::exp2(-12.0 * u));
      q[j] = sample_in_table(table, h[j], {rng.next_double(), rng.next_double()});
      const Vec3d o{h[j], 0, 0};
      batch.set(j, {o, normalize(Vec3d{q[j].x, q[j].y, m_lens.rear_z_mm()} - o)});
    }
    spread_trial_wavelengths(m_lens, m_options, batch, wavelength_counter);
    m_lens.trace_from_film_batch(batch);
    m_trial_rays += batch.count;
    for (int j = 0; j < batch.count && drawn.size() < kMaxDrawn; ++j)
      if (batch.fate[j] == RayFate::Passed) drawn.push_back({q[j], h[j]});
  }
  return drawn;
}

// Builds the interval's table and decides whether the interval is done or is to be halved
// (then also finds the chief ray at its middle).
void ExitPupilSampler::IntervalSplitter::settle(Interval& leaf, int splits) {
  if (leaf.done) return;
  const double h0 = edge_mm(leaf.edge0), h1 = edge_mm(leaf.edge1);
  uint64_t seed = (uint64_t(leaf.edge0) << 32 | uint64_t(leaf.edge1)) + 1;
  const Seeds* inherited = leaf.parent_seeds.get();
  leaf.table = build_table(h0, h1, leaf, seed, inherited, &leaf.seeds, 1);
  if (leaf.table.empty && leaf.parent && !leaf.parent->empty) {
    // The trials found no light here, but the parent's did somewhere in this half or the
    // other: light this close to a rim can be too rare for them (the pupil's area goes to
    // zero at the rim). Draw from the parent's table at this half's radii (it covers
    // them) and build again from the rays that pass, so that the interval holding the
    // rim keeps being halved; where none passes, the parent's table serves this half.
    leaf.drawn = passing_draws(*leaf.parent, h0, h1, (uint64_t(leaf.edge0) << 32 | uint64_t(leaf.edge1)) + 2);
    if (!leaf.drawn.empty()) {
      seed = (uint64_t(leaf.edge0) << 32 | uint64_t(leaf.edge1)) + 3;
      inherited = &leaf.drawn;
      leaf.table = build_table(h0, h1, leaf, seed, inherited, &leaf.seeds, 1);
    }
  }
  if (leaf.table.empty && leaf.parent && !leaf.parent->empty) {
    leaf.table = *leaf.parent;
    leaf.done = true;
    return;
  }
  // Intervals halved kDeepSplits times or more lie next to a rim, where the pupil's
  // area goes to zero: there a table is checked at more radii with more rays, against a
  // lower bar that a table this close to the rim can reach (the one-cell dilation of a
  // sliver costs a few percent), so that survival stays above 90% up to the rim.
  const bool deep = splits >= kDeepSplits;
  leaf.done = leaf.table.empty || end_survival(leaf.table, h0, h1, deep ? 5 : 2, deep ? 16 : 4) >=
                                      (deep ? kDeepSplitSurvival : kSplitSurvival);
  if (!leaf.done && splits == m_options.max_splits) {
    // The last halving and still wasteful. Where the table passes less than half of its
    // rays at an end, the interval holds the rim itself (the pupil shrinks to nothing
    // across it), and the trials, few at the radii where the pupil is largest, can miss
    // its thinnest parts by more than a cell (measured: 1 passing ray with pdf 0 in
    // 64,000 traced 2 nm inside the rim of fisheye.16mm). Built again from the same
    // trials with a three-cell dilation: it serves a few nanometres of film radius
    // where almost no light passes, so the rays it wastes do not matter.
    if (std::min(end_survival(leaf.table, h0, h0, 2, 4), end_survival(leaf.table, h1, h1, 2, 4)) < 0.5)
      leaf.table = build_table(h0, h1, leaf, seed, inherited, nullptr, 3);
    leaf.done = true;
  }
  if (!leaf.done) leaf.chief_mid = find_chief_ray_rear_x_mm(m_lens, edge_mm((leaf.edge0 + leaf.edge1) / 2));
}

std::vector<ExitPupilSampler::Interval> ExitPupilSampler::IntervalSplitter::split() {
  const int n_tables = m_options.radial_tables;
  std::vector<std::optional<double>> chief(size_t(n_tables) + 1);
  tbb::parallel_for(0, n_tables + 1,
                    [&](int i) { chief[size_t(i)] = find_chief_ray_rear_x_mm(m_lens, edge_mm(i << kMaxSplits)); });
  m_chief_rays = 200LL * (n_tables + 1);
  std::vector<Interval> leaves(static_cast<size_t>(n_tables));
  for (int i = 0; i < n_tables; ++i)
    leaves[size_t(i)] = {
        i << kMaxSplits, (i + 1) << kMaxSplits, chief[size_t(i)], chief[size_t(i) + 1], {}, {}, {}, {}, {}, {}, false};
  // Bounded work: on a lens whose tables waste rays everywhere (a garbled prescription),
  // every interval would be halved kMaxSplits times (2^16 tables each, hours of tracing).
  // The tables of a level are complete, only looser than wanted, so the halving stops
  // when the next level would exceed the budget (the shipped lenses use at most 143).
  const size_t max_tables = size_t(kMaxTablesPerRadialTable) * size_t(n_tables);
  for (int splits = 0;; ++splits) {
    tbb::parallel_for(size_t(0), leaves.size(), [&](size_t k) { settle(leaves[k], splits); });
    const size_t halved = size_t(std::count_if(leaves.begin(), leaves.end(), [](const Interval& l) { return !l.done; }));
    if (leaves.size() + halved > max_tables) break;
    std::vector<Interval> next;
    bool split_any = false;
    for (Interval& leaf : leaves) {
      if (leaf.done) {
        next.push_back(std::move(leaf));
        continue;
      }
      split_any = true;
      m_chief_rays += 200;
      const int mid = (leaf.edge0 + leaf.edge1) / 2;
      auto parent = std::make_shared<const Table>(std::move(leaf.table));
      auto parent_seeds = std::make_shared<const Seeds>(std::move(leaf.seeds));
      next.push_back({leaf.edge0, mid, leaf.chief0, leaf.chief_mid, {}, {}, {}, parent, parent_seeds, {}, false});
      next.push_back({mid, leaf.edge1, leaf.chief_mid, leaf.chief1, {}, {}, {}, parent, parent_seeds, {}, false});
    }
    leaves.swap(next);
    if (!split_any) break;
  }
  return leaves;
}

}  // namespace lr
