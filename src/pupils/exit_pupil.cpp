#include "pupils/exit_pupil.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "core/error.h"
#include "core/rng.h"
#include "pupils/exit_pupil_build.h"
#include "pupils/exit_pupil_iris.h"

namespace lr {

namespace {

// Axial position of the rear surface's rim (film at 0): the vertex minus the surface's sag
// toward the film at its clear semi-aperture.
double rear_rim_z_mm(const LensSystem& lens) {
  const LensSystem::Surface& rear = lens.surfaces().back();
  return lens.rear_z_mm() - rear.shape.sag_toward_film_mm(rear.aperture_radius_mm);
}

// The error of check_rear_rim_clears_film: the option, or the rear surface's line.
InputError film_error(const LensSystem& lens, const std::string& film_option, const std::string& message) {
  if (!film_option.empty()) return InputError::for_option(film_option, message);
  const LensPrescription& rx = lens.prescription();
  return InputError(FileLoc{rx.path, rx.surfaces.back().source_line}, message);
}

// An even asphere's sag need not be largest at its rim: rear_sampling_radius_mm bounds the
// crossing heights by the sag's range over the clear aperture (sag_max_mm, with the
// tracer's margin), so all of it must lie in front of the film (issue 25: a rear surface
// that bulged past the film plane hit an internal check).
void check_rear_asphere_clears_film(const LensSystem& lens, const std::string& film_option) {
  const LensSystem::Surface& rear = lens.surfaces().back();
  if (rear.shape.kind != SurfaceKind::EvenAsphere || lens.rear_z_mm() - rear.shape.sag_max_mm > 0.0) return;
  char msg[320];
  std::snprintf(msg, sizeof msg,
                "at film %.6g mm the rear surface (line %d), an even asphere, bulges %.6g mm toward the film inside "
                "its clear aperture, up to or past the film plane: the film must be more than %.6g mm from the rear vertex",
                lens.film_distance_mm(), lens.prescription().surfaces.back().source_line, rear.shape.sag_max_mm,
                rear.shape.sag_max_mm);
  throw film_error(lens, film_option, msg);
}

}  // namespace

void check_rear_rim_clears_film(const LensSystem& lens, const std::string& film_option) {
  const double z_rim = rear_rim_z_mm(lens);
  if (z_rim > 0.0) {
    check_rear_asphere_clears_film(lens, film_option);
    return;
  }
  const LensPrescription& rx = lens.prescription();
  char msg[320];
  std::snprintf(msg, sizeof msg,
                "at film %.6g mm the rim of the rear surface (line %d) lies %.6g mm behind the film plane: the film "
                "must be more than %.6g mm from the rear vertex",
                lens.film_distance_mm(), rx.surfaces.back().source_line, -z_rim, lens.film_distance_mm() - z_rim);
  throw film_error(lens, film_option, msg);
}

double rear_sampling_radius_mm(const LensSystem& lens, double film_radius_mm) {
  const LensSystem::Surface& rear = lens.surfaces().back();
  const double a = rear.aperture_radius_mm;
  const double d = lens.rear_z_mm();
  const double z_rim = rear_rim_z_mm(lens);
  LR_CHECK(z_rim > 0.0);  // check_rear_rim_clears_film, called where the lens is set up
  // The crossing height f(rho) = rho g + h |1 - g|, g = d / z(rho), grows with the height
  // rho on the surface (z(rho) is monotonic; for g decreasing, df/drho = g + (rho - h) g' > 0
  // both for rho >= h and rho < h), so the rim bounds it.
  if (rear.shape.kind != SurfaceKind::EvenAsphere) {
    const double g = d / z_rim;
    return a * g + std::abs(film_radius_mm) * std::abs(1.0 - g);
  }
  // An even asphere's sag need not grow with the height, so bound f by the sag's range over
  // the aperture (SurfaceShape's sag_min/max): rho g(rho) <= a max g and |1 - g| <= its
  // larger value at the two extremes of z.
  const double z_near = d - rear.shape.sag_max_mm, z_far = d - rear.shape.sag_min_mm;
  LR_CHECK(z_near > 0.0);
  const double g_max = d / z_near;
  const double spread = std::max(std::abs(1.0 - d / z_near), std::abs(1.0 - d / z_far));
  return a * g_max + std::abs(film_radius_mm) * spread;
}

namespace {

// Relative growth of the union of an opening turned over [-t / 2, t / 2], per radian of t:
// to first order the edge in direction psi moves out by |dr/dpsi| t / 2, so the union gains
// integral of r |dr/dpsi| dpsi t / 2 (for a regular N-gon: tan(pi / N) / 2 per radian).
double union_growth_per_rad(const Iris& iris) {
  constexpr int n = 8192;
  std::vector<double> r(n + 1);
  for (int i = 0; i <= n; ++i) r[size_t(i)] = iris.boundary_radius_mm(2.0 * std::numbers::pi * i / n);
  double area = 0, growth = 0;
  for (int i = 0; i < n; ++i) {
    area += 0.5 * r[size_t(i)] * r[size_t(i)] * (2.0 * std::numbers::pi / n);
    growth += 0.5 * (r[size_t(i)] + r[size_t(i) + 1]) * std::abs(r[size_t(i) + 1] - r[size_t(i)]);
  }
  return 0.5 * growth / area;
}

}  // namespace

ExitPupilSampler::ExitPupilSampler(const LensSystem& lens, double film_half_diagonal_mm,
                                   const ExitPupilOptions& options)
    : m_max_radius_mm(film_half_diagonal_mm),
      m_film_distance_mm(lens.film_distance_mm()),
      m_stop_diameter_mm(lens.stop_diameter_mm()),
      m_inv_max_radius_mm(1.0 / film_half_diagonal_mm) {
  LR_CHECK(options.radial_tables > 0 && options.grid >= 4 && options.grid <= 256 && options.grid % 2 == 0 &&
           options.rays_per_cell > 0);
  LR_CHECK(film_half_diagonal_mm > 0);
  LR_CHECK(options.radial_tables <= (1 << 14) && options.max_splits >= 0 && options.max_splits <= kMaxSplits);
  LR_CHECK(options.angle_bin_growth > 0);
  check_rear_rim_clears_film(lens);
  const auto start = std::chrono::steady_clock::now();
  m_iris_shape = lens.iris_shape();
  const Iris* iris = lens.iris();
  if (!iris || !iris->has_blades()) {
    IntervalSplitter splitter(lens, *this, options);
    std::vector<Interval> intervals = splitter.split();
    index_tables(m_sets.emplace_back(), intervals, options.radial_tables);
    m_trial_rays = splitter.trial_rays();
  } else {
    // Blades: the tables of the lens with the circular stop of the iris's bounding circle
    // (every ray through the iris passes it), carved per bin of corner angles.
    LensSystem envelope = lens;
    envelope.set_iris({});
    envelope.set_stop_diameter_mm(std::min(2.0 * iris->outer_radius_mm(), lens.max_stop_diameter_mm()));
    IntervalSplitter splitter(envelope, *this, options);
    std::vector<Interval> intervals = splitter.split();
    TableSet circle;
    index_tables(circle, intervals, options.radial_tables);
    const double period = 2.0 * std::numbers::pi / iris->shape().blades;
    // At most 64 bins (33 sets; a 3-blade iris would ask for about 120).
    m_angle_bins =
        2 * std::clamp(int(std::ceil(period * union_growth_per_rad(*iris) / (2.0 * options.angle_bin_growth))), 1, 32);
    set_up_angle_bins(iris->first_corner_rad(), iris->shape().blades);
    const IrisCarver carver(lens, *iris, m_angle_bins, options);
    m_sets.assign(size_t(m_angle_bins / 2 + 1), TableSet{{}, circle.bin_table, circle.table_v_end});
    for (TableSet& set : m_sets) set.tables.resize(circle.tables.size());
    std::atomic<long long> carving_rays{0};
    tbb::parallel_for(size_t(0), circle.tables.size(), [&](size_t t) {
      std::vector<Table> carved = carver.carve(circle.tables[t], carving_rays);
      for (size_t k = 0; k < m_sets.size(); ++k) m_sets[k].tables[t] = std::move(carved[k]);
    });
    m_trial_rays = splitter.trial_rays() + carving_rays;
  }
  m_build_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

void ExitPupilSampler::index_tables(TableSet& set, std::vector<Interval>& intervals, int n_tables) {
  // Lookup: the table holding the start of each of the m_bin_count coarse bins of v, from
  // which table_index scans forward past the (rare) narrower intervals inside the bin.
  const int fine_count = n_tables << kMaxSplits;
  m_bin_count = n_tables << kBinSplits;
  set.bin_table.resize(size_t(m_bin_count));
  constexpr int shift = kMaxSplits - kBinSplits;
  for (Interval& interval : intervals) {
    for (int b = (interval.edge0 + (1 << shift) - 1) >> shift; (b << shift) < interval.edge1; ++b)
      set.bin_table[size_t(b)] = int(set.tables.size());
    set.table_v_end.push_back(double(interval.edge1) / fine_count);
    set.tables.push_back(std::move(interval.table));
  }
}

// Bin b of the m_bin_count equal bins of v = f(h / R), f(u) = (1 - a) u + a u^2 (a =
// kTableWarp), maps to the table whose interval contains it: before any splitting, intervals
// R / ((1 - a) N) wide at the centre and R / ((1 + a) N) at the corner.
int ExitPupilSampler::table_index(const TableSet& set, double film_radius_mm) const {
  const double u = film_radius_mm * m_inv_max_radius_mm;
  const double v = u * (1.0 - kTableWarp + kTableWarp * u);
  int t = set.bin_table[size_t(std::clamp(int(v * m_bin_count), 0, m_bin_count - 1))];
  while (size_t(t) + 1 < set.tables.size() && v >= set.table_v_end[size_t(t)]) ++t;
  return t;
}

namespace {
// A pseudo-angle of the direction (x, y) != 0: increases with the angle from +x
// counter-clockwise as it, from 0 to 4 over a full turn, one unit per quadrant (the
// "diamond angle": the position on the unit L1 circle), at the cost of one division.
double pseudo_angle(double x, double y) {
  if (y >= 0) return x >= 0 ? y / (x + y) : 1 - x / (y - x);
  return x < 0 ? 2 - y / (-x - y) : 3 + x / (x - y);
}
}  // namespace

void ExitPupilSampler::set_up_angle_bins(double first_corner_rad, int blades) {
  // gamma = corner - phi in bins of 2 pi / (N K): bin k holds gamma within half a bin of
  // k 2 pi / (N K) (mod the iris's period 2 pi / N), i.e. theta = alpha - phi, alpha the
  // corner plus half a bin, in [k, k + 1) bins (mod K).
  const int sectors = blades * m_angle_bins;
  const double bin_rad = 2.0 * std::numbers::pi / sectors;
  const double alpha = first_corner_rad + 0.5 * bin_rad;
  m_alpha_cos = std::cos(alpha), m_alpha_sin = std::sin(alpha);
  m_sector_edges.resize(size_t(sectors) + 1);
  for (int j = 0; j < sectors; ++j) m_sector_edges[size_t(j)] = pseudo_angle(std::cos(j * bin_rad), std::sin(j * bin_rad));
  m_sector_edges[0] = 0.0, m_sector_edges[size_t(sectors)] = 4.0;
  // d(pseudo-angle)/d(angle) >= 1/2, so a sector spans at least pi / (N K) of pseudo-angle,
  // more than a cell of 4 / (2 N K): a cell holds at most one sector start.
  const int cells = 2 * sectors;
  m_cells_per_pseudo_angle = cells / 4.0;
  m_sector_at_cell.resize(size_t(cells));
  int j = 0;
  for (int cell = 0; cell < cells; ++cell) {
    const double start = cell / m_cells_per_pseudo_angle;
    while (j + 1 < sectors && m_sector_edges[size_t(j) + 1] <= start) ++j;
    m_sector_at_cell[size_t(cell)] = j;
  }
}

std::pair<int, bool> ExitPupilSampler::angle_set(double c, double s) const {
  if (m_angle_bins == 1) return {0, false};
  // theta = alpha - phi: (cos theta, sin theta) from (c, s) = (cos phi, sin phi).
  const double p = pseudo_angle(m_alpha_cos * c + m_alpha_sin * s, m_alpha_sin * c - m_alpha_cos * s);
  const int last_sector = int(m_sector_edges.size()) - 2;
  int j = m_sector_at_cell[size_t(std::clamp(int(p * m_cells_per_pseudo_angle), 0, int(m_sector_at_cell.size()) - 1))];
  if (j < last_sector && p >= m_sector_edges[size_t(j) + 1]) ++j;
  const int k = j % m_angle_bins;  // bin k > K / 2 mirrors bin K - k
  return k <= m_angle_bins / 2 ? std::pair{k, false} : std::pair{m_angle_bins - k, true};
}

bool ExitPupilSampler::covers(Vec2d film_point_mm) const {
  return film_point_mm.x * film_point_mm.x + film_point_mm.y * film_point_mm.y <= m_max_radius_mm * m_max_radius_mm;
}

double ExitPupilSampler::sampled_area_mm2(int table, int set) const {
  return m_sets[size_t(set)].tables[size_t(table)].area_mm2;
}

ExitPupilSampler::TableInfo ExitPupilSampler::table_info(int table, int set) const {
  const Table& t = m_sets[size_t(set)].tables[size_t(table)];
  return {t.h0, t.h1, t.cell_w, t.cell_h, t.cols, t.rows, int(t.active_count)};
}

std::optional<ExitPupilSampler::Bounds> ExitPupilSampler::sampled_bounds(double film_radius_mm) const {
  const auto [set, mirrored] = angle_set(1.0, 0.0);
  const Table& t = m_sets[size_t(set)].tables[size_t(table_index(m_sets[size_t(set)], film_radius_mm))];
  if (t.empty) return std::nullopt;
  int col0 = t.cols, col1 = -1, row0 = t.rows, row1 = -1;
  for (int row = 0; row < t.rows; ++row)
    for (int col = 0; col < t.cols; ++col)
      if (t.active(row, col)) {
        col0 = std::min(col0, col), col1 = std::max(col1, col);
        row0 = std::min(row0, row), row1 = std::max(row1, row);
      }
  // to_rear is increasing in both coordinates (its scales stay positive), so the cells'
  // outer corners map to the box's.
  const Vec2d lo = t.to_rear({t.x0 + col0 * t.cell_w, t.y0 + row0 * t.cell_h}, film_radius_mm);
  const Vec2d hi = t.to_rear({t.x0 + (col1 + 1) * t.cell_w, t.y0 + (row1 + 1) * t.cell_h}, film_radius_mm);
  if (mirrored) return Bounds{{lo.x, -hi.y}, {hi.x, -lo.y}};
  return Bounds{lo, hi};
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
  const double inv_h = h > 0 ? 1.0 / h : 0.0;
  const double c = h > 0 ? film_point_mm.x * inv_h : 1.0, s = film_point_mm.y * inv_h;
  const auto [set, mirrored] = angle_set(c, s);
  const Table& t = m_sets[size_t(set)].tables[size_t(table_index(m_sets[size_t(set)], h))];
  if (t.empty) return std::nullopt;
  Vec2d local = sample_in_table(t, h, u);
  if (mirrored) local.y = -local.y;
  // Rotate from the table's frame (film point on +x) to the film point's angle.
  return Sample{{c * local.x - s * local.y, s * local.x + c * local.y},
                t.inv_area_mm2 / (t.scale_x_at(h) * t.scale_y_at(h))};
}

double ExitPupilSampler::pdf(Vec2d film_point_mm, Vec2d rear_point_mm) const {
  // Not std::hypot: several times slower, and film coordinates (mm) cannot overflow.
  const double h = std::sqrt(film_point_mm.x * film_point_mm.x + film_point_mm.y * film_point_mm.y);
  const double c = h > 0 ? film_point_mm.x / h : 1.0, s = h > 0 ? film_point_mm.y / h : 0.0;
  const auto [set, mirrored] = angle_set(c, s);
  const Table& t = m_sets[size_t(set)].tables[size_t(table_index(m_sets[size_t(set)], h))];
  if (t.empty) return 0.0;
  const double y_table = -s * rear_point_mm.x + c * rear_point_mm.y;
  const Vec2d local = t.from_rear({c * rear_point_mm.x + s * rear_point_mm.y, mirrored ? -y_table : y_table}, h);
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
  LR_CHECK(pupil.film_distance_mm() == lens.film_distance_mm() && pupil.stop_diameter_mm() == lens.stop_diameter_mm() &&
           pupil.iris_shape() == lens.iris_shape());
  check_rear_rim_clears_film(lens);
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
        const double w = irradiance_weight(cos_theta[j], d, pdf[j]) * sampled.transmission[j];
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
  // Relative to the axis (surveyed here if the caller did not ask for field 0; once: a
  // centre that no light reaches stays 0, and so does every relative illumination).
  std::optional<double> centre;
  for (const FieldSurveyPoint& p : survey.points)
    if (p.field_fraction == 0.0) centre = p.irradiance_sr;
  if (!centre) {
    const double zero = 0.0;
    centre = compute_field_survey(lens, pupil, std::span<const double>(&zero, 1), rays_per_point)
                 .points[0]
                 .irradiance_sr;
  }
  for (FieldSurveyPoint& p : survey.points) p.relative_illumination = *centre > 0 ? p.irradiance_sr / *centre : 0.0;
  return survey;
}

double pupil_band_edge_nm(int edge) {
  // Equal steps of x = 1/λ² between 380 and 780 nm.
  const double x_min = 1 / (780.0 * 780.0), x_max = 1 / (380.0 * 380.0);
  const double x = x_max - (x_max - x_min) * double(edge) / kPupilWavelengthBands;
  return edge == 0 ? 380.0 : edge == kPupilWavelengthBands ? 780.0 : 1 / std::sqrt(x);
}

int pupil_band_of(double wavelength_nm) {
  int band = 0;
  while (band + 1 < kPupilWavelengthBands && wavelength_nm >= pupil_band_edge_nm(band + 1)) ++band;
  return band;
}

ExitPupilOptions pupil_band_options(int band, ExitPupilOptions options) {
  options.wavelength_min_nm = pupil_band_edge_nm(band);
  options.wavelength_max_nm = pupil_band_edge_nm(band + 1);
  return options;
}

}  // namespace lr
