// Where camera rays are drawn on the plane of the rear vertex (z = film distance, lens frame),
// and with what density.
//
// Rear-element sampling: a disk centred on the axis that contains every point where a ray
// from the film point can cross that plane on its way into the lens. The rear surface is
// curved, so its rim is not on the vertex plane: a ray from an off-axis film point to the
// far side of the rim crosses the vertex plane OUTSIDE the clear semi-aperture a. A disk of
// radius a (the seed method) therefore misses light at the edge of the field (measured:
// the 22 mm wide angle loses about 60% of the irradiance at 90% of the half-diagonal).
//
// Exit-pupil sampling (issue 4): ExitPupilSampler draws points only where light from the
// film point can pass, from tables built by tracing.
#pragma once
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "core/sampling.h"
#include "core/vec.h"
#include "optics/lens_system.h"

namespace lr {

// Radius (mm) of the disk on the rear-vertex plane that contains every crossing point of
// rays from a film point at distance film_radius_mm from the axis that hit the rear
// surface inside its clear aperture. With the rim at axial position z_rim (film at 0) and
// the vertex plane at d, the line from film height h through the rim point at height a
// meets the plane at height a d / z_rim + h |1 - d / z_rim| at most.
// Requires the rear surface's rim in front of the film (check_rear_rim_clears_film).
double rear_sampling_radius_mm(const LensSystem& lens, double film_radius_mm);
// Throws InputError naming film_option when the film plane cuts the rear surface (its rim
// lies behind the film: a lens too close to the film, or a rear surface bulging toward it).
// Called by everything that samples the rear plane (pupil tables, surveys, the camera).
// Where the film distance is not the user's (a .zmx's image distance, the infinity focus),
// callers check first with film_option "": the error then names the lens file and its rear
// surface's line, since no option put the film there.
void check_rear_rim_clears_film(const LensSystem& lens, const std::string& film_option = "--film");

// Film irradiance per unit radiance carried by one camera ray (Kolb et al. 1995 eq. 4):
// E = integral of L cos(theta) cos(theta') / |x' - x|^2 dA'. With x' on the rear-vertex
// plane, parallel to the film at distance d, theta' = theta and |x' - x| = d / cos(theta),
// so the integrand is exactly L cos^4(theta) / d^2 and the estimator's weight is
// cos^4(theta) / (d^2 pdf(x')), pdf in 1/mm^2 (= A cos^4 / d^2 for uniform sampling of area A).
inline double irradiance_weight(double cos_theta, double film_distance_mm, double pdf_per_mm2) {
  const double c2 = cos_theta * cos_theta;
  return c2 * c2 / (film_distance_mm * film_distance_mm * pdf_per_mm2);
}

// x (mm) of the rear-vertex-plane point (x, 0) whose ray from film point (h, 0, 0) crosses
// the centre of the stop (the chief ray; the stop's current size does not matter). nullopt
// when no ray from there reaches the stop plane around its centre.
std::optional<double> find_chief_ray_rear_x_mm(const LensSystem& lens, double film_radius_mm);

struct ExitPupilOptions {
  int radial_tables = 64;  // film radii over [0, half-diagonal]
  int grid = 192;          // cells per side of each table's fine grid (at most 256)
  int rays_per_cell = 2;   // trial rays per traced fine cell (jittered over the cell and the radius interval)
  // Each film-radius interval is halved at most this many times (see IntervalSplitter; at
  // most ExitPupilSampler::kMaxSplits).
  int max_splits = 16;
  // With an iris (see ExitPupilSampler): how much larger than one pupil the union over an
  // angle bin may be (it sets the number of bins).
  double angle_bin_growth = 0.015;
  // Dispersive lenses: the trial rays' wavelengths are spread over this range (nm), and the
  // tables hold for every wavelength in it.
  double wavelength_min_nm = 380, wavelength_max_nm = 780;
};

// Exit-pupil tables. Table i covers film radii [r_i, r_{i+1}] (R the film half-diagonal;
// the intervals narrow toward the corner, see table_index): its cells are those through
// which some ray from SOME film point in that interval passes (trial rays jitter the film
// radius across the interval), so a table never leaves out light for any film point it
// serves. The lens is rotationally symmetric: tables are built for film points on +x and
// rotated to the film point's angle; the pupil is mirror symmetric about the meridional
// plane, which is enforced.
// Each table is found in three passes of trial rays: a coarse search of the whole rear disk
// (plus, when it finds almost nothing, a bound on the stop's preimage around the chief ray,
// for tiny stops), a 32 x 16 pass over that box that classifies cells as full, empty or
// partial, and a fine grid over the tightened box in which only cells near a
// partial or mixed neighbourhood are traced (cells deep inside are taken as passing:
// conservative). Passing cells are dilated by one cell, then sampled uniformly (a
// piecewise-constant density warped in O(1), see Table). Built for one film distance and
// stop; rebuild when either changes.
// An iris with blades (issue 11) breaks the rotational symmetry: the pupil then also depends
// on the angle gamma of the iris's corners relative to the film point's direction (period
// 2 pi / N). The tables come in sets, one per bin of gamma (angle_bins() = K bins centred
// on k 2 pi / (N K)), made from the tables of the same lens with the circular stop of the
// iris's bounding circle (which every ray through the iris passes): each of those tables is
// carved, per bin, down to the cells through which some ray from its film radii can cross
// the stop inside the iris turned anywhere over the bin (IrisCarver, exit_pupil_iris.h: the
// crossings are traced, the iris test is analytic). Bins are narrow enough that the union
// of the turned irises is about 1.5% larger than one (angle_bin_growth). The pupil for
// -gamma is the mirror image of that for gamma, so bins k and K - k share a set (mirrored
// in y). The mask (a weight) does not change the tables.
class ExitPupilSampler {
 public:
  ExitPupilSampler(const LensSystem& lens, double film_half_diagonal_mm, const ExitPupilOptions& options = {});

  struct Sample {
    Vec2d point_mm;      // on the rear-vertex plane, lens frame
    double pdf_per_mm2;  // density of point_mm
  };
  // film_point_mm must satisfy covers(). nullopt: no light reaches this film point.
  std::optional<Sample> sample(Vec2d film_point_mm, Vec2d u) const;
  double pdf(Vec2d film_point_mm, Vec2d rear_point_mm) const;
  bool covers(Vec2d film_point_mm) const;

  double build_seconds() const { return m_build_seconds; }
  double film_distance_mm() const { return m_film_distance_mm; }
  double stop_diameter_mm() const { return m_stop_diameter_mm; }
  const IrisShape& iris_shape() const { return m_iris_shape; }  // the tables hold for this iris
  // Bins of the corner angle (1 for a circular stop) and the table sets built for them.
  int angle_bins() const { return m_angle_bins; }
  int table_sets() const { return int(m_sets.size()); }
  double film_half_diagonal_mm() const { return m_max_radius_mm; }
  // Tables of set `set` (the first set: the circular stop's only one, or the bin whose
  // corner points at the film point).
  int table_count(int set = 0) const { return int(m_sets[size_t(set)].tables.size()); }
  // Area (mm^2) of the cells table i samples at the near end of its interval: a measure of
  // the pupil's size.
  double sampled_area_mm2(int table, int set = 0) const;
  // The table that serves film radius h, and what it is (diagnostics: scripts, tests).
  int table_at(double film_radius_mm, int set = 0) const { return table_index(m_sets[size_t(set)], film_radius_mm); }
  struct TableInfo {
    double h0_mm = 0, h1_mm = 0;          // film radii served
    double cell_w_mm = 0, cell_h_mm = 0;  // fine cell size
    int cols = 0, rows = 0;
    int active_cells = 0;  // after dilation
  };
  TableInfo table_info(int table, int set = 0) const;
  // The smallest box on the rear-vertex plane (lens frame, mm) that holds every point
  // sample() draws for film point (film_radius_mm, 0); nullopt when no light reaches it.
  struct Bounds {
    Vec2d min_mm, max_mm;
  };
  std::optional<Bounds> sampled_bounds(double film_radius_mm) const;
  long long trial_rays() const { return m_trial_rays; }

 private:
  struct Table {
    // Table frame: rotated so that the film point is on +x; then the table point q maps to
    // the rear-plane point (shift(h) + sx(h) q.x, sy(h) q.y), all three linear in h across
    // the interval and sx(h0) = sy(h0) = 1. The shift follows the chief ray's crossing, or,
    // where the pupil's extent changes fast with h (at the rim of a fisheye's image circle
    // one edge of the sliver is fixed while the other sweeps across it), shift and scales
    // follow the pupil's extent measured at both ends, so that the union over the interval
    // stays tight. The density picks up the Jacobian 1 / (sx sy).
    double h0 = 0, h1 = 0, shift_mm = 0, shift_per_mm = 0, scale_x_per_mm = 0, scale_y_per_mm = 0;
    double shift_at(double h) const { return shift_mm + shift_per_mm * (h - h0); }
    double scale_x_at(double h) const { return 1.0 + scale_x_per_mm * (h - h0); }
    double scale_y_at(double h) const { return 1.0 + scale_y_per_mm * (h - h0); }
    Vec2d to_rear(Vec2d q, double h) const { return {shift_at(h) + scale_x_at(h) * q.x, scale_y_at(h) * q.y}; }
    Vec2d from_rear(Vec2d p, double h) const { return {(p.x - shift_at(h)) / scale_x_at(h), p.y / scale_y_at(h)}; }
    double x0 = 0, y0 = 0, cell_w = 0, cell_h = 0;  // grid origin and cell size (table frame)
    int cols = 0, rows = 0;
    double area_mm2 = 0, inv_area_mm2 = 0;  // of the active cells (table frame); the density is uniform over them
    bool empty = true;
    // The inverse-CDF warp of the piecewise-constant density (marginal over rows, then
    // conditional within the row) without a search: active cells are numbered row-major;
    // a row holds numbers [begin, begin + count), usually of one run of columns starting at
    // first_col (else their columns are listed in `columns`), and guide[g] is the row holding
    // number floor(g n / kGuide), from which a short forward scan finds the row of any number.
    struct Row {
      uint32_t begin = 0, count = 0;
      double inv_count = 0;  // 0 for an empty row
      uint8_t first_col = 0;
      bool contiguous = true;
    };
    static constexpr int kGuide = 256;
    uint32_t active_count = 0;
    std::vector<Row> row_info;
    std::vector<uint8_t> columns;  // of every active cell, row-major
    std::vector<uint8_t> guide;    // kGuide entries
    std::vector<uint64_t> active_bits;  // rows * cols bits, row-major: pdf() lookups
    bool active(int row, int col) const {
      const size_t i = size_t(row) * size_t(cols) + size_t(col);
      return (active_bits[i >> 6] >> (i & 63)) & 1;
    }
  };
  // Film radii of the tables: narrower intervals toward the film corner, where the pupil
  // changes fastest with the radius (vignetting, cat's eyes), and halved where a table
  // wastes rays at an end of its interval; see table_index and IntervalSplitter.
  static constexpr double kTableWarp = 0.5;

 public:
  static constexpr int kMaxSplits = 16;

 private:
  static constexpr int kBinSplits = 5;  // lookup bins: N 2^kBinSplits equal bins of v
  static constexpr double kSplitSurvival = 0.94;
  static constexpr int kDeepSplits = 8;
  static constexpr int kMaxTablesPerRadialTable = 4;  // the split budget (IntervalSplitter::split)
  static constexpr double kDeepSplitSurvival = 0.92;
  // Tables by film radius, with table_index's lookup (m_bin_count bins of v).
  struct TableSet {
    std::vector<Table> tables;
    std::vector<int> bin_table;      // bin of v (table_index) -> the table holding the bin's start
    std::vector<double> table_v_end;  // by table: the end of its interval of v
  };
  int table_index(const TableSet& set, double film_radius_mm) const;
  // The set serving a film point in direction (c, s) (unit), and whether its tables are
  // mirrored (y -> -y in the table frame) for it.
  std::pair<int, bool> angle_set(double c, double s) const;
  void set_up_angle_bins(double first_corner_rad, int blades);
  double radius_for_v(double v) const;  // film radius at v = f(h / R) (table_index)
  // A table-frame point (film point on +x at radius h) drawn with the table's density.
  static Vec2d sample_in_table(const Table& table, double h, Vec2d u);

  // Building, in exit_pupil_build.h: passing points (rear plane point, film radius) handed
  // between search stages and from a table to its halves; the builder of one table; the
  // split loop that picks the film-radius intervals and builds their tables.
  using Seeds = std::vector<std::pair<Vec2d, double>>;
  class TableBuilder;
  class IrisCarver;
  // Numbers the cells that are `on` (rows * cols, row-major) of a table whose grid is set
  // and builds its warp; a table without such cells stays empty. (TableBuilder, IrisCarver.)
  static void set_active_cells(Table& table, const std::vector<unsigned char>& on);
  struct Interval;
  class IntervalSplitter;
  // Takes the tables of the final intervals (by film radius; the radial_tables equal
  // intervals, split) and sets up table_index's lookup.
  void index_tables(TableSet& set, std::vector<Interval>& intervals, int n_tables);

  std::vector<TableSet> m_sets;  // by angle bin 0 .. K / 2 (one for a circular stop)
  int m_bin_count = 0;
  int m_angle_bins = 1;
  // The bin of a film direction without atan2 (angle_set): theta = alpha - phi, with alpha
  // the first corner plus half a bin, is cut into N K sectors of 2 pi / (N K); sector j
  // starts at the pseudo-angle m_sector_edges[j], and the sector at the start of each of the
  // cells of equal pseudo-angle m_sector_at_cell (narrower than any sector).
  double m_alpha_cos = 1, m_alpha_sin = 0;
  std::vector<double> m_sector_edges;  // N K + 1, the last = 4 (a full turn)
  std::vector<int> m_sector_at_cell;
  double m_cells_per_pseudo_angle = 0;
  IrisShape m_iris_shape;
  double m_max_radius_mm = 0;
  double m_film_distance_mm = 0;
  double m_stop_diameter_mm = 0;
  double m_inv_max_radius_mm = 0;
  double m_build_seconds = 0;
  long long m_trial_rays = 0;
};

// Wavelength bands of a dispersive lens's exit-pupil tables (issue 9): one ExitPupilSampler
// per band, built with ExitPupilOptions::wavelength_min/max_nm at the band's edges. A single
// set over 380-780 nm also holds at every wavelength, but with a small stop the union of the
// pupils over the whole range is so much larger than the pupil at one wavelength that the
// interval splitter halves in vain (measured: the 1953 Angenieux at 0.3 of its stop, 5419
// tables and 290 s instead of 64 tables and 1.2 s). Three bands equal in 1/λ² (the variable
// in which dispersion is nearly linear) keep 64 tables and >= 95% survival there.
inline constexpr int kPupilWavelengthBands = 3;
double pupil_band_edge_nm(int edge);   // edge in [0, kPupilWavelengthBands]: 380, 440, 542, 780
int pupil_band_of(double wavelength_nm);  // clamped to the bands
ExitPupilOptions pupil_band_options(int band, ExitPupilOptions options = {});

// Field survey (issue 4, `lens info --film F --aperture A`): at each film radius, by tracing.
struct FieldSurveyPoint {
  double field_fraction = 0;           // of the half-diagonal
  double film_radius_mm = 0;
  double irradiance_sr = 0;            // E / L: projected solid angle of the exit pupil (sr)
  double irradiance_std_error_sr = 0;  // Monte Carlo standard error of irradiance_sr
  double relative_illumination = 0;    // irradiance / irradiance at the centre (vignetting and cos^4)
  double survival_rear = 0;            // fraction of rear-element samples whose ray passes
  double survival_pupil = 0;           // same with exit-pupil sampling
};
struct FieldSurvey {
  std::vector<FieldSurveyPoint> points;
  double pupil_build_seconds = 0;
};
// Uses `rays_per_point` samples per mode and point (fixed seed). The film point lies on the
// +x axis; irradiance from exit-pupil sampling (the lower-variance estimate).
FieldSurvey compute_field_survey(const LensSystem& lens, double film_half_diagonal_mm,
                                 std::span<const double> field_fractions, int rays_per_point = 100000);
// The same with tables already built for this lens, film distance and stop (their film
// half-diagonal is the survey's).
FieldSurvey compute_field_survey(const LensSystem& lens, const ExitPupilSampler& pupil,
                                 std::span<const double> field_fractions, int rays_per_point = 100000);

}  // namespace lr
