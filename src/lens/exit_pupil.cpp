#include "lens/exit_pupil.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <numbers>

#include "core/error.h"
#include "core/rng.h"

namespace lr {

double rear_sampling_radius_mm(const LensSystem& lens, double film_radius_mm) {
  const LensSystem::Surface& rear = lens.surfaces().back();
  const double a = rear.aperture_radius_mm;
  const double d = lens.rear_z_mm();
  const double r = rear.radius_mm;
  // Rim position: sag toward the film R - sign(R) sqrt(R^2 - a^2) (lens_system.h).
  const double z_rim = r == 0.0 ? d : d - (r - std::copysign(std::sqrt(std::max(0.0, r * r - a * a)), r));
  LR_CHECK(z_rim > 0.0);
  // The crossing height f(rho) = rho g + h |1 - g|, g = d / z(rho), grows with the height
  // rho on the surface (z(rho) is monotonic; for g decreasing, df/drho = g + (rho - h) g' > 0
  // both for rho >= h and rho < h), so the rim bounds it.
  const double g = d / z_rim;
  return a * g + std::abs(film_radius_mm) * std::abs(1.0 - g);
}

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

struct Rect {
  double x0 = 0, x1 = 0, y1 = 0;  // x in [x0, x1], y in [-y1, y1]
  bool valid = false;
  void include(double x, double y) {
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
};

}  // namespace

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

ExitPupilSampler::ExitPupilSampler(const LensSystem& lens, double film_half_diagonal_mm,
                                   const ExitPupilOptions& options)
    : m_max_radius_mm(film_half_diagonal_mm),
      m_film_distance_mm(lens.film_distance_mm()),
      m_stop_diameter_mm(lens.stop_diameter_mm()),
      m_inv_max_radius_mm(1.0 / film_half_diagonal_mm) {
  LR_CHECK(options.radial_tables > 0 && options.grid >= 4 && options.grid <= 256 && options.grid % 2 == 0 &&
           options.rays_per_cell > 0);
  LR_CHECK(film_half_diagonal_mm > 0);
  const auto start = std::chrono::steady_clock::now();
  const int n_tables = options.radial_tables;
  const int grid = options.grid;
  const int k_fine = options.rays_per_cell;
  std::atomic<long long> trial_rays{0};

  // Builds the table for film radii [h0, h1] from the chief-ray crossings at both ends; the
  // rng stream is keyed on the interval, so the table does not depend on the thread.
  // `inherited`: passing points (rear plane, absolute; film radius) of the table of the
  // interval this one halves; where it passed light, this one's search starts too. The
  // table's own passing points go to seeds_out for its halves.
  using Seeds = std::vector<std::pair<Vec2d, double>>;
  auto build_table = [&](double h0, double h1, const std::optional<double>& chief0,
                         const std::optional<double>& chief1, uint64_t seed, const Seeds* inherited,
                         Seeds* seeds_out, int dilation) {
    Table table;
    Pcg32 rng(seed, 0x5eed00e1ULL);
    long long rays = 0;
    const double d = lens.rear_z_mm();
    table.h0 = h0;
    table.h1 = h1;
    // The pupil moves with the film radius about as the chief ray does, so the table is
    // stored relative to the chief crossing interpolated linearly across its interval (the
    // union over the interval stays tight).
    if (chief0 && chief1) {
      table.shift_mm = *chief0;
      table.shift_per_mm = (*chief1 - *chief0) / (h1 - h0);
    }
    // Trial rays: from a film radius drawn in [h0, h1] through the table-frame point q,
    // traced in batches by the vectorised tracer; run() calls on_pass for those that pass.
    struct Trial {
      Vec2d q;
      int cell;
      double h = 0;  // the film radius it was traced from (set by run)
    };
    std::vector<Trial> trials;
    LensRayBatch batch;
    auto run = [&](auto&& on_pass) {
      for (size_t first = 0; first < trials.size(); first += LensRayBatch::kCapacity) {
        const int n = int(std::min<size_t>(LensRayBatch::kCapacity, trials.size() - first));
        batch.count = n;
        for (int j = 0; j < n; ++j) {
          Trial& t = trials[first + size_t(j)];
          const Vec2d q = t.q;
          // The film radius: uniform over the interval for a third of the trials, and for the
          // others at distances from one end spread evenly in log scale down to 1 / 4096 of
          // the interval. Parts of the union that only the pupils at (or very near) an end
          // reach, as at the start of the interval holding the rim of an image circle where
          // the pupil shrinks to nothing, would otherwise get too few trials (missed light:
          // bias).
          const double u = rng.next_double();
          const int mode = int((first + size_t(j)) % 3);
          const double t_end = std::exp2(-12.0 * u);
          const double h = t.h = mode == 0 ? h0 + (h1 - h0) * u : mode == 1 ? h0 + (h1 - h0) * t_end : h1 - (h1 - h0) * t_end;
          const Vec3d o{h, 0, 0};
          const Vec2d p = table.to_rear(q, h);
          batch.set(j, {o, normalize(Vec3d{p.x, p.y, d} - o)});
        }
        lens.trace_from_film_batch(batch);
        for (int j = 0; j < n; ++j)
          if (batch.fate[j] == RayFate::Passed) on_pass(trials[first + size_t(j)]);
      }
      rays += (long long)trials.size();
      trials.clear();
    };
    // Every crossing lies within this disk (absolute frame): in the table frame, x within
    // [lo, hi] over the interval's shifts and |y| below y_lim (changed with the frame).
    const double s_abs = rear_sampling_radius_mm(lens, h1);
    double lo = -s_abs - std::max(table.shift_mm, table.shift_at(h1));
    double hi = s_abs - std::min(table.shift_mm, table.shift_at(h1));
    double y_lim = s_abs;

    // 1) Coarse search of that half box (y >= 0; the pupil is symmetric).
    constexpr int coarse_x = 24, coarse_y = 12, k_coarse = 2;
    const double cell_x = (hi - lo) / coarse_x, cell_y = s_abs / coarse_y;
    Rect box;
    int coarse_passed = 0;
    // Passing trial points (point, film radius) handed from one search stage to the next:
    // a pupil much smaller than the box may get no hit from the next stage's uniform trials.
    constexpr size_t max_seeds = 256;
    Seeds seeds;
    auto keep_seed = [&](const Trial& t, Seeds& out) {
      if (out.size() < max_seeds) out.push_back({t.q, t.h});
    };
    for (int row = 0; row < coarse_y; ++row)
      for (int col = 0; col < coarse_x; ++col)
        for (int k = 0; k < k_coarse; ++k)
          trials.push_back({{lo + (col + rng.next_double()) * cell_x, (row + rng.next_double()) * cell_y}, 0});
    run([&](const Trial& t) {
      box.include(t.q.x, t.q.y);
      ++coarse_passed;
      keep_seed(t, seeds);
    });
    // A pupil far smaller than the coarse cells (near the rim of an image circle) is found
    // by the coarse trials only by chance; the parent table's passing points find it.
    if (inherited)
      for (const auto& [p, h] : *inherited) {
        if (h < h0 || h > h1) continue;
        const Vec2d q = table.from_rear(p, h);
        box.include(q.x, q.y);
        ++coarse_passed;
        if (seeds.size() < max_seeds) seeds.push_back({q, h});
      }
    if (box.valid) {
      // Coarse cells near a detected one may pass light that their few trials missed (thin
      // cusps of cat's-eye pupils): two cells of margin.
      box.x0 -= 2 * cell_x;
      box.x1 += 2 * cell_x;
      box.y1 += 2 * cell_y;
    }
    // Small stops pass light through regions the coarse trials can miss: bound the preimage
    // of the stop disc around the chief ray by its linearisation (an ellipse with
    // semi-axes r_stop / |ds/dq|), doubled for the curvature of the map.
    if (coarse_passed < 16) {
      std::vector<LensHit> path;
      const double r_stop = 0.5 * lens.stop_diameter_mm();
      for (const int end : {0, 1}) {
        const auto& xc = end ? chief1 : chief0;
        if (!xc) continue;
        const double h = end ? h1 : h0;
        const double eps = 1e-4 * s_abs;
        rays += 3;
        const auto sx_plus = stop_crossing_mm(lens, h, {*xc + eps, 0}, path);
        const auto sx_minus = stop_crossing_mm(lens, h, {*xc - eps, 0}, path);
        const auto sy = stop_crossing_mm(lens, h, {*xc, eps}, path);
        if (!sx_plus || !sx_minus || !sy) continue;
        const double ex = 2.0 * r_stop / std::max(std::abs(sx_plus->x - sx_minus->x) / (2 * eps), 1e-9);
        const double ey = 2.0 * r_stop / std::max(std::abs(sy->y) / eps, 1e-9);
        const double local = *xc - table.shift_at(h);
        box.include(local - ex, ey);
        box.include(local + ex, ey);
      }
    }
    if (!box.valid) {
      trial_rays += rays;
      return table;
    }
    box.x0 = std::max(box.x0, lo);
    box.x1 = std::min(box.x1, hi);
    box.y1 = std::min(box.y1, s_abs);

    // Region growing on a grid whose cells are indexed row * cols + col: every inactive
    // cell next to an active one gets k more trial rays and joins (spreading the search) if
    // one passes. This follows the thin cusps of cat's-eye pupils that sparse passes miss.
    // `mirror` maps rows below the traced half onto it (the fine grid spans y < 0 too).
    auto grow = [&](int cols, int rows, int first_row, auto&& is_active, auto&& activate, auto&& random_point, int k) {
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
          for (int j = 0; j < k; ++j) trials.push_back({random_point(idx % cols, idx / cols), idx});
        run([&](const Trial& t) {
          if (is_active(t.cell)) return;
          activate(t);
          push_neighbours(t.cell / cols, t.cell % cols, next);
        });
        frontier.swap(next);
        next.clear();
      }
    };

    // 2) Classify a 32 x 16 grid over the box (y >= 0) by k_mid trial rays per cell (count
    //    of passing rays), grow it, and take the tight box of passing points. Repeated over
    //    that tight box while the passing points fill less than half of the grid's box in x
    //    or y: a pupil thinner than a mid cell (the sliver at the rim of a fisheye's image
    //    circle) would otherwise span few fine cells, and the one-cell dilation below would
    //    dominate its area.
    constexpr int mid_x = 32, mid_y = 16;
    constexpr int k_mid = 2, k_grow_mid = 8, max_mid_passes = 4;
    Rect mid_box;  // the box the mid grid spans (y in [0, y1])
    double mw = 0, mh = 0;
    std::vector<int> mid_count;
    Rect tight;
    bool mid_found = false;
    auto mid_stage = [&](const Rect& start) {
      mid_box = start;
      mid_found = false;
      for (int mid_pass = 0; mid_pass < max_mid_passes; ++mid_pass) {
        const double pw = (mid_box.x1 - mid_box.x0) / mid_x, ph = mid_box.y1 / mid_y;
        std::vector<int> count(size_t(mid_x) * mid_y, 0);
        auto point = [&](int col, int row) {
          return Vec2d{mid_box.x0 + (col + rng.next_double()) * pw, (row + rng.next_double()) * ph};
        };
        Rect found;
        Seeds next_seeds;
        for (int row = 0; row < mid_y; ++row)
          for (int col = 0; col < mid_x; ++col)
            for (int k = 0; k < k_mid; ++k) trials.push_back({point(col, row), row * mid_x + col});
        run([&](const Trial& t) {
          ++count[size_t(t.cell)];
          found.include(t.q.x, t.q.y);
          keep_seed(t, next_seeds);
        });
        // The previous stage's passing points mark their cells partial (never full: that
        // takes k_mid passing trials of this stage).
        for (const auto& [q, h] : seeds) {
          const double gx = (q.x - mid_box.x0) / pw, gy = std::abs(q.y) / ph;
          if (!(gx >= 0 && gx < mid_x && gy < mid_y)) continue;
          int& n = count[size_t(gy) * mid_x + size_t(gx)];
          n = std::max(n, 1);
          found.include(q.x, q.y);
          if (next_seeds.size() < max_seeds) next_seeds.push_back({q, h});
        }
        grow(
            mid_x, mid_y, 0, [&](int idx) { return count[size_t(idx)] > 0; },
            [&](const Trial& t) {
              count[size_t(t.cell)] = 1;  // partial: traced finely below
              found.include(t.q.x, t.q.y);
              keep_seed(t, next_seeds);
            },
            point, k_grow_mid);
        seeds.swap(next_seeds);
        if (!found.valid) {
          if (mid_pass > 0) break;  // keep the previous pass (it found light in this box)
          tight = mid_box;  // the stop-preimage bound found nothing either: search it finely
          mw = pw, mh = ph;
          mid_count = std::move(count);
          break;
        }
        mid_found = true;
        mw = pw, mh = ph;
        mid_count = std::move(count);
        const bool thin = found.x1 - found.x0 < 0.5 * (mid_box.x1 - mid_box.x0) || found.y1 < 0.5 * mid_box.y1;
        // Two cells of margin: room for the fine region growing to follow thin cusps.
        tight.x0 = std::max(mid_box.x0, found.x0 - 2 * mw);
        tight.x1 = std::min(mid_box.x1, found.x1 + 2 * mw);
        tight.y1 = std::min(mid_box.y1, found.y1 + 2 * mh);
        tight.valid = true;
        if (!thin || mid_pass + 1 == max_mid_passes) break;
        mid_box = tight;
      }
    };
    mid_stage(box);

    // 2b) Where the pupil's extent changes across the interval faster than the chief ray
    //     moves (one edge of a sliver sweeps while the other stays), the union over the
    //     interval is much larger than the pupil at any one radius. Measure the extent at
    //     both ends (rays from exactly h0 and h1, uniform over the tight box), and if the
    //     union is more than 8% wider or taller than the larger end, map both ends' extents
    //     onto each other (Table::to_rear) and redo the mid stage in that frame.
    if (mid_found) {
      constexpr int k_end = 2048;
      Rect ends[2];
      int end_passed[2] = {0, 0};
      for (const int e : {0, 1}) {
        const double h = e ? h1 : h0;
        const Vec3d o{h, 0, 0};
        for (int first = 0; first < k_end; first += LensRayBatch::kCapacity) {
          Vec2d p[LensRayBatch::kCapacity];
          batch.count = LensRayBatch::kCapacity;
          for (int j = 0; j < batch.count; ++j) {
            p[j] = table.to_rear({tight.x0 + (tight.x1 - tight.x0) * rng.next_double(), tight.y1 * rng.next_double()}, h);
            batch.set(j, {o, normalize(Vec3d{p[j].x, p[j].y, d} - o)});
          }
          lens.trace_from_film_batch(batch);
          for (int j = 0; j < batch.count; ++j)
            if (batch.fate[j] == RayFate::Passed) {
              ends[e].include(p[j].x, p[j].y);
              ++end_passed[e];
            }
        }
        rays += k_end;
      }
      if (end_passed[0] >= 32 && end_passed[1] >= 32) {
        // Extents in the current frame (union) and of each end (absolute).
        const double u0 = std::min(ends[0].x0 - table.shift_at(h0), ends[1].x0 - table.shift_at(h1));
        const double u1 = std::max(ends[0].x1 - table.shift_at(h0), ends[1].x1 - table.shift_at(h1));
        const double w0 = ends[0].x1 - ends[0].x0, w1 = ends[1].x1 - ends[1].x0;
        const double y0 = ends[0].y1, y1 = ends[1].y1;
        const bool loose = u1 - u0 > 1.03 * std::max(w0, w1) || std::max(y0, y1) > 1.03 * std::min(y0, y1);
        if (loose && w0 > 0 && w1 > 0 && y0 > 0 && y1 > 0) {
          Table frame = table;
          frame.shift_mm = ends[0].x0;
          frame.shift_per_mm = (ends[1].x0 - ends[0].x0) / (h1 - h0);
          frame.scale_x_per_mm = (w1 / w0 - 1.0) / (h1 - h0);
          frame.scale_y_per_mm = (y1 / y0 - 1.0) / (h1 - h0);
          // A box in the old frame, in the new one: at fixed h the map between them is affine
          // and its coefficients are ratios of linear functions of h (monotonic), so the
          // corners at both ends bound it.
          auto convert = [&](double x0, double x1, double ymax) {
            Rect r;
            for (const double h : {h0, h1})
              for (const double x : {x0, x1}) {
                const Vec2d q = frame.from_rear(table.to_rear({x, ymax}, h), h);
                r.include(q.x, q.y);
              }
            return r;
          };
          const Rect limits = convert(lo, hi, y_lim);
          const Rect start = convert(mid_box.x0, mid_box.x1, mid_box.y1);
          for (auto& [q, h] : seeds) q = frame.from_rear(table.to_rear(q, h), h);
          table = frame;
          lo = limits.x0, hi = limits.x1, y_lim = limits.y1;
          mid_stage(start);
        }
      }
    }
    // State of the 3 x 3 neighbourhood of each mid cell: +1 all full, -1 all empty (cells
    // outside the box count as empty), 0 mixed; looked up for the mid cell containing q
    // (0 outside the mid grid's box).
    std::vector<signed char> mid_state(mid_count.size());
    for (int r = 0; r < mid_y; ++r)
      for (int c = 0; c < mid_x; ++c) {
        bool all_full = true, all_empty = true;
        for (int dr = -1; dr <= 1; ++dr)
          for (int dc = -1; dc <= 1; ++dc) {
            // Row -1 mirrors row 0 (the box is symmetric about y = 0).
            const int r2 = r + dr < 0 ? 0 : r + dr, c2 = c + dc;
            const int n = (r2 < mid_y && c2 >= 0 && c2 < mid_x) ? mid_count[size_t(r2) * mid_x + c2] : 0;
            all_full = all_full && n == k_mid;
            all_empty = all_empty && n == 0;
          }
        mid_state[size_t(r) * mid_x + c] = all_full ? 1 : (all_empty ? -1 : 0);
      }
    auto neighbourhood = [&](Vec2d q) {
      const double gx = (q.x - mid_box.x0) / mw, gy = std::abs(q.y) / mh;
      if (!(gx >= 0 && gx < mid_x && gy < mid_y)) return 0;
      return int(mid_state[size_t(gy) * mid_x + size_t(gx)]);
    };

    // 3) Fine grid over the tight box (rows y >= 0 traced, mirrored): cells deep inside
    //    the pupil pass, cells far outside do not, the rest are traced; then grown. Where
    //    passing cells reach an edge of the box that is not the bound of all crossings
    //    (lo, hi, y_lim), the pupil may go on beyond it: that edge moves out by a quarter of
    //    the box and the grid is traced again.
    std::vector<unsigned char> pass(size_t(grid) * size_t(grid), 0);
    double cw = 0, ch = 0;
    // A uniform sample (reservoir) of the fine stage's passing trials: the seeds handed on.
    Seeds fine_seeds;
    long long fine_passed = 0;
    for (int attempt = 0;; ++attempt) {
      fine_seeds.clear();
      fine_passed = 0;
      cw = (tight.x1 - tight.x0) / grid, ch = 2.0 * tight.y1 / grid;
      std::fill(pass.begin(), pass.end(), 0);
      auto fine_point = [&](int col, int row) {
        return Vec2d{tight.x0 + (col + rng.next_double()) * cw, -tight.y1 + (row + rng.next_double()) * ch};
      };
      auto activate_fine = [&](const Trial& t) {
        const int row = t.cell / grid, col = t.cell % grid;
        pass[size_t(t.cell)] = pass[size_t(grid - 1 - row) * grid + col] = 1;
      };
      auto fine_pass = [&](const Trial& t) {
        activate_fine(t);
        if (fine_seeds.size() < max_seeds) {
          fine_seeds.push_back({t.q, t.h});
        } else if (const uint64_t j = rng.next_u32() % uint64_t(fine_passed + 1); j < max_seeds) {
          fine_seeds[size_t(j)] = {t.q, t.h};
        }
        ++fine_passed;
      };
      for (int row = grid / 2; row < grid; ++row)
        for (int col = 0; col < grid; ++col) {
          const Vec2d centre{tight.x0 + (col + 0.5) * cw, -tight.y1 + (row + 0.5) * ch};
          const int state = mid_found ? neighbourhood(centre) : 0;
          if (state == 1) activate_fine({centre, row * grid + col});
          if (state != 0) continue;
          for (int k = 0; k < k_fine; ++k) trials.push_back({fine_point(col, row), row * grid + col});
        }
      run(fine_pass);
      constexpr int k_grow = 8;
      grow(grid, grid, grid / 2, [&](int idx) { return pass[size_t(idx)] != 0; }, fine_pass, fine_point, k_grow);
      bool left = false, right = false, top = false;
      for (int i = 0; i < grid; ++i) {
        left = left || pass[size_t(i) * grid];
        right = right || pass[size_t(i) * grid + grid - 1];
        top = top || pass[size_t(grid - 1) * grid + size_t(i)];
      }
      left = left && tight.x0 > lo;
      right = right && tight.x1 < hi;
      top = top && tight.y1 < y_lim;
      if (!(left || right || top) || attempt == 3) break;
      const double grow_x = 0.25 * (tight.x1 - tight.x0), grow_y = 0.25 * tight.y1;
      if (left) tight.x0 = std::max(lo, tight.x0 - grow_x);
      if (right) tight.x1 = std::min(hi, tight.x1 + grow_x);
      if (top) tight.y1 = std::min(y_lim, tight.y1 + grow_y);
    }
    // 4) Dilate by `dilation` cells (one, except at the rim of an image circle: see the
    //    split loop) so that boundary cells whose passing part the trials missed are still
    //    sampled.
    table.cols = table.rows = grid;
    table.active_bits.assign((size_t(grid) * size_t(grid) + 63) / 64, 0);
    // The (2 dilation + 1)^2 dilation as two passes: along rows, then along columns.
    std::vector<unsigned char> row_dilated(pass.size(), 0);
    for (int row = 0; row < grid; ++row)
      for (int col = 0; col < grid; ++col) {
        const size_t i = size_t(row) * size_t(grid) + size_t(col);
        for (int c = std::max(0, col - dilation); c <= std::min(grid - 1, col + dilation) && !row_dilated[i]; ++c)
          row_dilated[i] = pass[size_t(row) * size_t(grid) + size_t(c)];
      }
    table.row_info.resize(size_t(grid));
    for (int row = 0; row < grid; ++row) {
      Table::Row& info = table.row_info[size_t(row)];
      info.begin = uint32_t(table.columns.size());
      for (int col = 0; col < grid; ++col) {
        const size_t i = size_t(row) * size_t(grid) + size_t(col);
        bool on = false;
        for (int r = std::max(0, row - dilation); r <= std::min(grid - 1, row + dilation) && !on; ++r)
          on = row_dilated[size_t(r) * size_t(grid) + size_t(col)];
        if (!on) continue;
        table.active_bits[i >> 6] |= uint64_t(1) << (i & 63);
        if (info.count == 0) info.first_col = uint8_t(col);
        info.contiguous = info.contiguous && col == info.first_col + int(info.count);
        table.columns.push_back(uint8_t(col));
        ++info.count;
      }
      info.inv_count = info.count ? 1.0 / info.count : 0.0;
    }
    trial_rays += rays;
    if (seeds_out)
      for (const auto& [q, h] : fine_seeds.empty() ? seeds : fine_seeds) seeds_out->push_back({table.to_rear(q, h), h});
    table.active_count = uint32_t(table.columns.size());
    if (table.active_count == 0) return table;
    table.guide.resize(Table::kGuide);
    for (int g = 0, row = 0; g < Table::kGuide; ++g) {
      const uint32_t k = uint32_t(double(g) / Table::kGuide * table.active_count);
      while (table.row_info[size_t(row)].begin + table.row_info[size_t(row)].count <= k) ++row;
      table.guide[size_t(g)] = uint8_t(row);
    }
    table.x0 = tight.x0;
    table.y0 = -tight.y1;
    table.cell_w = cw;
    table.cell_h = ch;
    table.area_mm2 = double(table.active_count) * cw * ch;
    table.inv_area_mm2 = 1.0 / table.area_mm2;
    table.empty = false;
    return table;
  };

  // Fraction of rays drawn from the table that pass, at the worst of `points` film radii
  // spread evenly over its interval, ends included (next to the rim of an image circle the
  // inside of an interval can waste more than either end), from `batches` x 64 rays each.
  auto end_survival = [&](const Table& table, double h0, double h1, int points, int batches) {
    Pcg32 rng(17, 0x5eed00e2ULL);
    LensRayBatch batch;
    double worst = 1.0;
    for (int i = 0; i < points; ++i) {
      const double h = h0 + (h1 - h0) * i / (points - 1);
      int passed = 0;
      for (int k = 0; k < batches; ++k) {
        batch.count = LensRayBatch::kCapacity;
        for (int j = 0; j < batch.count; ++j) {
          const Vec2d q = sample_in_table(table, h, {rng.next_double(), rng.next_double()});
          const Vec3d o{h, 0, 0};
          batch.set(j, {o, normalize(Vec3d{q.x, q.y, lens.rear_z_mm()} - o)});
        }
        lens.trace_from_film_batch(batch);
        for (int j = 0; j < batch.count; ++j) passed += batch.fate[j] == RayFate::Passed;
      }
      worst = std::min(worst, double(passed) / (batches * LensRayBatch::kCapacity));
      trial_rays += batches * LensRayBatch::kCapacity;
    }
    return worst;
  };

  // Up to 256 passing rays (rear-plane point, film radius) among 4096 drawn from `table` at
  // film radii in [h0, h1]: half uniform, half at distances from h0 spread evenly in log
  // scale down to 1 / 4096 of the interval (in the interval that holds the rim of an image
  // circle, light passes only between h0 and the rim, which may be very close to h0).
  auto passing_draws = [&](const Table& table, double h0, double h1, uint64_t seed) {
    constexpr int kBatches = 64;
    constexpr size_t kMaxDrawn = 256;
    Pcg32 rng(seed, 0x5eed00e3ULL);
    LensRayBatch batch;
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
        batch.set(j, {o, normalize(Vec3d{q[j].x, q[j].y, lens.rear_z_mm()} - o)});
      }
      lens.trace_from_film_batch(batch);
      trial_rays += batch.count;
      for (int j = 0; j < batch.count && drawn.size() < kMaxDrawn; ++j)
        if (batch.fate[j] == RayFate::Passed) drawn.push_back({q[j], h[j]});
    }
    return drawn;
  };

  // Film-radius intervals in units of 1 / (N 2^S) of v = f(h / R) (see table_index): N equal
  // intervals, each halved (up to S = kMaxSplits times) while its table, sampled at either
  // end, passes fewer than kSplitSurvival of its rays. A table is the union of the pupils
  // over its interval, loose where the pupil shrinks fast with the radius (vignetting toward
  // the corners, the rim of a fisheye's image circle): those intervals get narrower. Only
  // the intervals next to such a rim go deep (the pupil's area goes to zero there, so the
  // interval that holds the rim never passes the test): a few tables per level.
  LR_CHECK(n_tables <= (1 << 14) && options.max_splits >= 0 && options.max_splits <= kMaxSplits);
  const int fine_count = n_tables << kMaxSplits;
  auto edge_mm = [&](int edge) { return radius_for_v(double(edge) / fine_count); };
  struct Leaf {
    int edge0 = 0, edge1 = 0;
    std::optional<double> chief0, chief1, chief_mid;
    Table table;
    Seeds seeds;                          // the table's passing points
    std::shared_ptr<const Table> parent;  // the table of the interval this one halves
    std::shared_ptr<const Seeds> parent_seeds;
    Seeds drawn;  // rays drawn from the parent's table that pass (when its own search found nothing)
    bool done = false;
  };
  std::vector<std::optional<double>> chief(size_t(n_tables) + 1);
  tbb::parallel_for(0, n_tables + 1,
                    [&](int i) { chief[size_t(i)] = find_chief_ray_rear_x_mm(lens, edge_mm(i << kMaxSplits)); });
  long long chief_rays = 200LL * (n_tables + 1);
  std::vector<Leaf> leaves(static_cast<size_t>(n_tables));
  for (int i = 0; i < n_tables; ++i)
    leaves[size_t(i)] = {i << kMaxSplits, (i + 1) << kMaxSplits, chief[size_t(i)], chief[size_t(i) + 1], {}, {}, {}, {}, {}, {}, false};
  for (int splits = 0;; ++splits) {
    tbb::parallel_for(size_t(0), leaves.size(), [&](size_t k) {
      Leaf& leaf = leaves[k];
      if (leaf.done) return;
      const double h0 = edge_mm(leaf.edge0), h1 = edge_mm(leaf.edge1);
      uint64_t seed = (uint64_t(leaf.edge0) << 32 | uint64_t(leaf.edge1)) + 1;
      const Seeds* inherited = leaf.parent_seeds.get();
      leaf.table = build_table(h0, h1, leaf.chief0, leaf.chief1, seed, inherited, &leaf.seeds, 1);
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
          leaf.table = build_table(h0, h1, leaf.chief0, leaf.chief1, seed, inherited, &leaf.seeds, 1);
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
      if (!leaf.done && splits == options.max_splits) {
        // The last halving and still wasteful. Where the table passes less than half of its
        // rays at an end, the interval holds the rim itself (the pupil shrinks to nothing
        // across it), and the trials, few at the radii where the pupil is largest, can miss
        // its thinnest parts by more than a cell (measured: 1 passing ray with pdf 0 in
        // 64,000 traced 2 nm inside the rim of fisheye.16mm). Built again from the same
        // trials with a three-cell dilation: it serves a few nanometres of film radius
        // where almost no light passes, so the rays it wastes do not matter.
        if (std::min(end_survival(leaf.table, h0, h0, 2, 4), end_survival(leaf.table, h1, h1, 2, 4)) < 0.5)
          leaf.table = build_table(h0, h1, leaf.chief0, leaf.chief1, seed, inherited, nullptr, 3);
        leaf.done = true;
      }
      if (!leaf.done) leaf.chief_mid = find_chief_ray_rear_x_mm(lens, edge_mm((leaf.edge0 + leaf.edge1) / 2));
    });
    std::vector<Leaf> next;
    bool split_any = false;
    for (Leaf& leaf : leaves) {
      if (leaf.done) {
        next.push_back(std::move(leaf));
        continue;
      }
      split_any = true;
      chief_rays += 200;
      const int mid = (leaf.edge0 + leaf.edge1) / 2;
      auto parent = std::make_shared<const Table>(std::move(leaf.table));
      auto parent_seeds = std::make_shared<const Seeds>(std::move(leaf.seeds));
      next.push_back({leaf.edge0, mid, leaf.chief0, leaf.chief_mid, {}, {}, {}, parent, parent_seeds, {}, false});
      next.push_back({mid, leaf.edge1, leaf.chief_mid, leaf.chief1, {}, {}, {}, parent, parent_seeds, {}, false});
    }
    leaves.swap(next);
    if (!split_any) break;
  }
  // Lookup: the table holding the start of each of the m_bin_count coarse bins of v, from
  // which table_index scans forward past the (rare) narrower intervals inside the bin.
  m_bin_count = n_tables << kBinSplits;
  m_bin_table.resize(size_t(m_bin_count));
  constexpr int shift = kMaxSplits - kBinSplits;
  for (Leaf& leaf : leaves) {
    for (int b = (leaf.edge0 + (1 << shift) - 1) >> shift; (b << shift) < leaf.edge1; ++b)
      m_bin_table[size_t(b)] = int(m_tables.size());
    m_table_v_end.push_back(double(leaf.edge1) / fine_count);
    m_tables.push_back(std::move(leaf.table));
  }
  m_trial_rays = trial_rays + chief_rays;
  m_build_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Bin b of the m_bin_count equal bins of v = f(h / R), f(u) = (1 - a) u + a u^2 (a =
// kTableWarp), maps to the table whose interval contains it: before any splitting, intervals
// R / ((1 - a) N) wide at the centre and R / ((1 + a) N) at the corner.
int ExitPupilSampler::table_index(double film_radius_mm) const {
  const double u = film_radius_mm * m_inv_max_radius_mm;
  const double v = u * (1.0 - kTableWarp + kTableWarp * u);
  int t = m_bin_table[size_t(std::clamp(int(v * m_bin_count), 0, m_bin_count - 1))];
  while (size_t(t) + 1 < m_tables.size() && v >= m_table_v_end[size_t(t)]) ++t;
  return t;
}

double ExitPupilSampler::radius_for_v(double v) const {
  // The inverse of f: the root in [0, 1] of a u^2 + (1 - a) u - v = 0.
  constexpr double a = kTableWarp;
  const double u = v >= 1.0 ? 1.0 : 2.0 * v / ((1.0 - a) + std::sqrt((1.0 - a) * (1.0 - a) + 4.0 * a * v));
  return u * m_max_radius_mm;
}

bool ExitPupilSampler::covers(Vec2d film_point_mm) const {
  return film_point_mm.x * film_point_mm.x + film_point_mm.y * film_point_mm.y <= m_max_radius_mm * m_max_radius_mm;
}

double ExitPupilSampler::sampled_area_mm2(int table) const { return m_tables[size_t(table)].area_mm2; }

ExitPupilSampler::TableInfo ExitPupilSampler::table_info(int table) const {
  const Table& t = m_tables[size_t(table)];
  return {t.h0, t.h1, t.cell_w, t.cell_h, t.cols, t.rows, int(t.active_count)};
}

Vec2d ExitPupilSampler::sample_in_table(const Table& t, double h, Vec2d u) {
  // Inverse CDF of the uniform density over the active cells: u.y picks the row by its share
  // of active cells and the position within it, u.x the cell within the row's run and the
  // position within the cell (the marginal-conditional warp, stratification preserved).
  constexpr double below_one = 0x1.fffffffffffffp-1;
  const uint32_t n = t.active_count;
  const double ty = u.y * double(n);
  const uint32_t k = std::min(uint32_t(ty), n - 1);
  int row = t.guide[std::min(size_t(u.y * Table::kGuide), size_t(Table::kGuide - 1))];
  while (t.row_info[size_t(row)].begin + t.row_info[size_t(row)].count <= k) ++row;
  const Table::Row& r = t.row_info[size_t(row)];
  const double fy = std::clamp((ty - double(r.begin)) * r.inv_count, 0.0, below_one);
  const double tx = u.x * double(r.count);
  const uint32_t j = std::min(uint32_t(tx), r.count - 1);
  const int col = r.contiguous ? r.first_col + int(j) : t.columns[r.begin + j];
  const double fx = std::min(tx - double(j), below_one);
  return t.to_rear({t.x0 + (col + fx) * t.cell_w, t.y0 + (row + fy) * t.cell_h}, h);
}

std::optional<ExitPupilSampler::Sample> ExitPupilSampler::sample(Vec2d film_point_mm, Vec2d u) const {
  // Not std::hypot: several times slower, and film coordinates (mm) cannot overflow.
  const double h = std::sqrt(film_point_mm.x * film_point_mm.x + film_point_mm.y * film_point_mm.y);
  const Table& t = m_tables[size_t(table_index(h))];
  if (t.empty) return std::nullopt;
  const Vec2d local = sample_in_table(t, h, u);
  // Rotate from the table's frame (film point on +x) to the film point's angle.
  const double inv_h = h > 0 ? 1.0 / h : 0.0;
  const double c = h > 0 ? film_point_mm.x * inv_h : 1.0, s = film_point_mm.y * inv_h;
  return Sample{{c * local.x - s * local.y, s * local.x + c * local.y},
                t.inv_area_mm2 / (t.scale_x_at(h) * t.scale_y_at(h))};
}

double ExitPupilSampler::pdf(Vec2d film_point_mm, Vec2d rear_point_mm) const {
  // Not std::hypot: several times slower, and film coordinates (mm) cannot overflow.
  const double h = std::sqrt(film_point_mm.x * film_point_mm.x + film_point_mm.y * film_point_mm.y);
  const Table& t = m_tables[size_t(table_index(h))];
  if (t.empty) return 0.0;
  const double c = h > 0 ? film_point_mm.x / h : 1.0, s = h > 0 ? film_point_mm.y / h : 0.0;
  const Vec2d local =
      t.from_rear({c * rear_point_mm.x + s * rear_point_mm.y, -s * rear_point_mm.x + c * rear_point_mm.y}, h);
  const double gx = (local.x - t.x0) / t.cell_w, gy = (local.y - t.y0) / t.cell_h;
  if (!(gx >= 0 && gx < t.cols && gy >= 0 && gy < t.rows)) return 0.0;
  return t.active(int(gy), int(gx)) ? t.inv_area_mm2 / (t.scale_x_at(h) * t.scale_y_at(h)) : 0.0;
}

FieldSurvey compute_field_survey(const LensSystem& lens, double film_half_diagonal_mm,
                                 std::span<const double> field_fractions, int rays_per_point) {
  const ExitPupilSampler pupil(lens, film_half_diagonal_mm);
  return compute_field_survey(lens, pupil, field_fractions, rays_per_point);
}

FieldSurvey compute_field_survey(const LensSystem& lens, const ExitPupilSampler& pupil,
                                 std::span<const double> field_fractions, int rays_per_point) {
  LR_CHECK(pupil.film_distance_mm() == lens.film_distance_mm() && pupil.stop_diameter_mm() == lens.stop_diameter_mm());
  const double film_half_diagonal_mm = pupil.film_half_diagonal_mm();
  FieldSurvey survey;
  survey.pupil_build_seconds = pupil.build_seconds();
  survey.points.resize(field_fractions.size());
  const double d = lens.rear_z_mm();
  tbb::parallel_for(size_t(0), field_fractions.size(), [&](size_t i) {
    FieldSurveyPoint& p = survey.points[i];
    p.field_fraction = field_fractions[i];
    p.film_radius_mm = std::min(field_fractions[i], 1.0) * film_half_diagonal_mm;
    const Vec3d x{p.film_radius_mm, 0, 0};
    Pcg32 rng(1000 + i);
    const double r_rear = rear_sampling_radius_mm(lens, p.film_radius_mm);
    long long rear_passed = 0, pupil_passed = 0;
    double irradiance_sum = 0, irradiance_sum2 = 0;
    // Both modes traced 64 rays at a time (the batch tracer, as the camera does).
    LensRayBatch rear, sampled;
    double cos_theta[LensRayBatch::kCapacity], pdf[LensRayBatch::kCapacity];
    for (int first = 0; first < rays_per_point; first += LensRayBatch::kCapacity) {
      const int n = std::min(LensRayBatch::kCapacity, rays_per_point - first);
      rear.count = n;
      sampled.count = 0;
      for (int j = 0; j < n; ++j) {
        const Vec2d q = concentric_sample_disk({rng.next_double(), rng.next_double()}) * r_rear;
        rear.set(j, {x, normalize(Vec3d{q.x, q.y, d} - x)});
        const auto s = pupil.sample({x.x, x.y}, {rng.next_double(), rng.next_double()});
        if (!s) continue;
        const Vec3d dir = normalize(Vec3d{s->point_mm.x, s->point_mm.y, d} - x);
        cos_theta[sampled.count] = dir.z;
        pdf[sampled.count] = s->pdf_per_mm2;
        sampled.set(sampled.count++, {x, dir});
      }
      lens.trace_from_film_batch(rear);
      for (int j = 0; j < n; ++j) rear_passed += rear.fate[j] == RayFate::Passed;
      if (sampled.count == 0) continue;
      lens.trace_from_film_batch(sampled);
      for (int j = 0; j < sampled.count; ++j) {
        if (sampled.fate[j] != RayFate::Passed) continue;
        ++pupil_passed;
        const double w = irradiance_weight(cos_theta[j], d, pdf[j]);
        irradiance_sum += w;
        irradiance_sum2 += w * w;
      }
    }
    p.irradiance_sr = irradiance_sum / rays_per_point;
    p.irradiance_std_error_sr =
        std::sqrt(std::max(0.0, irradiance_sum2 / rays_per_point - p.irradiance_sr * p.irradiance_sr) / rays_per_point);
    p.survival_rear = double(rear_passed) / rays_per_point;
    p.survival_pupil = double(pupil_passed) / rays_per_point;
  });
  // Relative to the axis (computed here if the caller did not ask for field 0).
  double centre = 0;
  for (const FieldSurveyPoint& p : survey.points)
    if (p.field_fraction == 0.0) centre = p.irradiance_sr;
  if (centre == 0.0) {
    const double zero = 0.0;
    centre = compute_field_survey(lens, pupil, std::span<const double>(&zero, 1), rays_per_point)
                 .points[0]
                 .irradiance_sr;
  }
  for (FieldSurveyPoint& p : survey.points) p.relative_illumination = centre > 0 ? p.irradiance_sr / centre : 0.0;
  return survey;
}

}  // namespace lr
