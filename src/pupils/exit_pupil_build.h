// Private to the exit-pupil sampler: how its tables are built (exit_pupil_build.cpp).
// TableBuilder finds the cells of one table by tracing trial rays; IntervalSplitter picks
// the film-radius intervals, halving those whose table wastes rays, and builds their tables.
#pragma once
#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <utility>
#include <vector>

#include "core/rng.h"
#include "pupils/exit_pupil.h"

namespace lr {

// Sets batch.spectral for a dispersive lens and gives its rays wavelengths spread over the
// spectral camera's range (exit_pupil_build.cpp).
void spread_trial_wavelengths(const LensSystem& lens, const ExitPupilOptions& options, LensRayBatch& batch,
                              uint64_t& counter);

// Builds the table for film radii [h0, h1] from the chief-ray crossings at both ends; the
// rng stream is keyed on the interval (`seed`), so the table does not depend on the thread.
// Stages: coarse search, mid stage (with a change of frame where the pupil's extent changes
// fast), fine grid, then dilation and the warp tables. One builder builds one table.
class ExitPupilSampler::TableBuilder {
 public:
  TableBuilder(const LensSystem& lens, double h0, double h1, const std::optional<double>& chief0,
               const std::optional<double>& chief1, uint64_t seed, const ExitPupilOptions& options);
  // `inherited`: passing points (rear plane, absolute; film radius) of the table of the
  // interval this one halves; where it passed light, this one's search starts too. The
  // table's own passing points go to seeds_out for its halves.
  Table build(const Seeds* inherited, Seeds* seeds_out, int dilation);
  long long rays() const { return m_rays; }

 private:
  struct Rect {
    double x0 = 0, x1 = 0, y1 = 0;  // x in [x0, x1], y in [-y1, y1]
    bool valid = false;
    void include(double x, double y);
  };
  // Trial rays: from a film radius drawn in [h0, h1] through the table-frame point q,
  // traced in batches by the vectorised tracer; run() calls on_pass for those that pass.
  struct Trial {
    Vec2d q;
    int cell;
    double h = 0;  // the film radius it was traced from (set by run)
  };
  // Passing trial points (point, film radius) handed from one search stage to the next:
  // a pupil much smaller than the box may get no hit from the next stage's uniform trials.
  static constexpr size_t kMaxSeeds = 256;
  static constexpr int kMidX = 32, kMidY = 16;
  static constexpr int kMid = 2;  // trial rays per mid cell

  template <class OnPass>
  void run(OnPass&& on_pass);
  template <class IsActive, class Activate, class RandomPoint>
  void grow(int cols, int rows, int first_row, IsActive&& is_active, Activate&& activate, RandomPoint&& random_point,
            int k);
  static void keep_seed(const Trial& t, Seeds& out);
  void search_coarse(const Seeds* inherited);
  void bound_stop_preimage();
  void run_mid_stage(const Rect& start);
  void change_frame_if_loose();
  std::vector<signed char> classify_mid_neighbourhoods() const;
  void trace_fine_grid();
  void fill_cells(int dilation);

  const LensSystem& m_lens;
  const ExitPupilOptions& m_options;
  const double m_h0, m_h1;
  const std::optional<double> m_chief0, m_chief1;  // chief-ray crossings at h0 and h1
  const int m_grid, m_rays_per_cell;
  const double m_rear_z_mm;
  Pcg32 m_rng;
  long long m_rays = 0;
  Table m_table;
  std::vector<Trial> m_trials;
  LensRayBatch m_batch;
  uint64_t m_wavelength_counter = 0;  // spread_trial_wavelengths
  // Every crossing lies within the disk of radius m_s_abs (absolute frame): in the table
  // frame, x within [m_lo, m_hi] over the interval's shifts and |y| below m_y_lim (changed
  // with the frame).
  double m_s_abs = 0, m_lo = 0, m_hi = 0, m_y_lim = 0;
  Seeds m_seeds;
  // Coarse search: the box it found.
  Rect m_box;
  int m_coarse_passed = 0;
  // Mid stage.
  Rect m_mid_box;  // the box the mid grid spans (y in [0, y1])
  double m_mid_w = 0, m_mid_h = 0;
  std::vector<int> m_mid_count;
  Rect m_tight;
  bool m_mid_found = false;
  // Fine grid.
  std::vector<unsigned char> m_pass;
  double m_cell_w = 0, m_cell_h = 0;
  // A uniform sample (reservoir) of the fine stage's passing trials: the seeds handed on.
  Seeds m_fine_seeds;
};

// A film-radius interval of the split loop, in units of 1 / (N 2^S) of v (see
// IntervalSplitter), with its table.
struct ExitPupilSampler::Interval {
  int edge0 = 0, edge1 = 0;
  std::optional<double> chief0, chief1, chief_mid;
  Table table;
  Seeds seeds;                          // the table's passing points
  std::shared_ptr<const Table> parent;  // the table of the interval this one halves
  std::shared_ptr<const Seeds> parent_seeds;
  Seeds drawn;  // rays drawn from the parent's table that pass (when its own search found nothing)
  bool done = false;
};

// Film-radius intervals in units of 1 / (N 2^S) of v = f(h / R) (see table_index): N equal
// intervals, each halved (up to S = kMaxSplits times) while its table, sampled at either
// end, passes fewer than kSplitSurvival of its rays. A table is the union of the pupils
// over its interval, loose where the pupil shrinks fast with the radius (vignetting toward
// the corners, the rim of a fisheye's image circle): those intervals get narrower. Only
// the intervals next to such a rim go deep (the pupil's area goes to zero there, so the
// interval that holds the rim never passes the test): a few tables per level.
class ExitPupilSampler::IntervalSplitter {
 public:
  IntervalSplitter(const LensSystem& lens, const ExitPupilSampler& sampler, const ExitPupilOptions& options);
  // The final intervals, by film radius, each with its table.
  std::vector<Interval> split();
  long long trial_rays() const { return m_trial_rays + m_chief_rays; }

 private:
  double edge_mm(int edge) const;
  Table build_table(double h0, double h1, const Interval& interval, uint64_t seed, const Seeds* inherited,
                    Seeds* seeds_out, int dilation);
  void settle(Interval& interval, int splits);
  double end_survival(const Table& table, double h0, double h1, int points, int batches);
  Seeds passing_draws(const Table& table, double h0, double h1, uint64_t seed);

  const LensSystem& m_lens;
  const ExitPupilSampler& m_sampler;
  const ExitPupilOptions& m_options;
  const int m_fine_count;
  std::atomic<long long> m_trial_rays{0};
  long long m_chief_rays = 0;
};

}  // namespace lr
