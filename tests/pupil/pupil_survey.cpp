// Dense survey of exit-pupil survival (issue 4's target: >= 90% wherever light passes).
// For every lens given (default: the shipped lenses/*.dat), focused at 10 m on full-frame
// film, fully open and at half the stop diameter: the survival of rear-element and
// exit-pupil samples at N film radii from 0 to 100% of the half-diagonal
// (compute_field_survey), the table build time, and, at each radius where the pupil keeps
// less than --report of its rays, what the table serving it looks like: its film-radius
// interval, its fine cell, and the passing area A = (rear survival) pi r_rear^2 in cells.
// With --from/--to the radii span that part of the half-diagonal instead (a close look at a
// fisheye's image-circle edge), and the last radius where rear sampling finds light is printed.
// Usage: pupil_survey [--radii N] [--rays N] [--report S] [--max-splits S] [--from F --to F] [lens.dat ...] (run from the repo root)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <string>
#include <vector>

#include "lens_files/lens_file.h"
#include "optics/lens_analysis.h"
#include "pupils/exit_pupil.h"

int main(int argc, char** argv) {
  using namespace lr;
  int radii = 101, rays = 20000;
  ExitPupilOptions options;
  double report = 0.92, from = 0.0, to = 1.0;
  std::vector<std::string> paths;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--radii" && i + 1 < argc) {
      radii = std::atoi(argv[++i]);
    } else if (a == "--rays" && i + 1 < argc) {
      rays = std::atoi(argv[++i]);
    } else if (a == "--max-splits" && i + 1 < argc) {
      options.max_splits = std::atoi(argv[++i]);
    } else if (a == "--from" && i + 1 < argc) {
      from = std::atof(argv[++i]);
    } else if (a == "--to" && i + 1 < argc) {
      to = std::atof(argv[++i]);
    } else if (a == "--report" && i + 1 < argc) {
      report = std::atof(argv[++i]);
    } else {
      paths.push_back(a);
    }
  }
  if (paths.empty()) {
    for (const auto& e : std::filesystem::directory_iterator("lenses"))
      if (e.is_regular_file() && e.path().extension() == ".dat") paths.push_back(e.path().string());
    std::sort(paths.begin(), paths.end());
  }
  constexpr double half_diagonal_mm = 0.5 * 43.27;
  std::vector<double> fractions(size_t(std::max(radii, 2)));
  for (size_t i = 0; i < fractions.size(); ++i) fractions[i] = from + (to - from) * double(i) / double(fractions.size() - 1);
  std::printf("| lens | stop | build s | tables | worst pupil survival where rear > 0 (field) | rear there |\n");
  std::printf("|---|---|---|---|---|---|\n");
  std::vector<std::string> details;
  for (const std::string& path : paths)
    for (const double stop : {1.0, 0.5}) {
      LensSystem lens(load_lens_file(path), 50.0);
      lens.set_film_distance_mm(film_distance_for_focus(lens, 10.0));
      lens.set_stop_diameter_mm(stop * lens.max_stop_diameter_mm());
      const ExitPupilSampler pupil(lens, half_diagonal_mm, options);
      const FieldSurvey survey = compute_field_survey(lens, pupil, fractions, rays);
      double worst = 2, worst_field = 0, worst_rear = 0, last_lit = -1;
      for (const FieldSurveyPoint& p : survey.points) {
        if (p.survival_rear <= 0) continue;
        last_lit = p.film_radius_mm;
        if (p.survival_pupil < worst) worst = p.survival_pupil, worst_field = p.field_fraction, worst_rear = p.survival_rear;
        if (p.survival_pupil >= report) continue;
        const ExitPupilSampler::TableInfo t = pupil.table_info(pupil.table_at(p.film_radius_mm));
        const double r = rear_sampling_radius_mm(lens, p.film_radius_mm);
        const double area = p.survival_rear * std::numbers::pi * r * r;
        char line[400];
        std::snprintf(line, sizeof line,
                      "%s stop %.1f field %.2f (h %.3f mm): pupil %.1f%%, rear %.3f%% (%d passed), table [%.4f, %.4f] "
                      "mm, cell %.4g x %.4g mm, %d active cells, passing area %.4g mm^2 = %.1f cells",
                      path.c_str(), stop, p.field_fraction, p.film_radius_mm, 100 * p.survival_pupil,
                      100 * p.survival_rear, int(std::lround(p.survival_rear * rays)), t.h0_mm, t.h1_mm, t.cell_w_mm,
                      t.cell_h_mm, t.active_cells, area, area / (t.cell_w_mm * t.cell_h_mm));
        details.push_back(line);
      }
      std::printf("| %s | %s | %.3f | %d | %.1f%% (%.*f%%) | %.3f%% |\n", path.c_str(), stop == 1.0 ? "open" : "half",
                  pupil.build_seconds(), pupil.table_count(), 100 * worst, to - from < 1 ? 4 : 0, 100 * worst_field,
                  100 * worst_rear);
      if (to - from < 1 && last_lit >= 0) {
        const double width_mm = (to - from) * half_diagonal_mm / double(fractions.size() - 1);
        char line[300];
        std::snprintf(line, sizeof line, "%s stop %.1f: last radius with rear-sampled light %.5f mm (step %.2g mm)",
                      path.c_str(), stop, last_lit, width_mm);
        details.push_back(line);
        // The worst survival at least delta inside that radius.
        for (const double delta_mm : {0.01, 0.003, 0.001, 0.0003, 0.0001, 0.0}) {
          double w = 2;
          for (const FieldSurveyPoint& p : survey.points)
            if (p.survival_rear > 0 && p.film_radius_mm <= last_lit - delta_mm) w = std::min(w, p.survival_pupil);
          if (w > 1) continue;
          std::snprintf(line, sizeof line, "  at least %.4f mm inside it: worst pupil survival %.1f%%", delta_mm, 100 * w);
          details.push_back(line);
        }
      }
      std::fflush(stdout);
    }
  std::printf("\nradii where the pupil keeps < %.0f%% of its rays (%d rays per point):\n", 100 * report, rays);
  for (const std::string& l : details) std::printf("%s\n", l.c_str());
}
