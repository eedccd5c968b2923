// Sweep specifications, the sweep grid, output naming and the contact sheet, without
// running the executable.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include <CLI/CLI.hpp>

#include "app/contact_sheet.h"
#include "app/lens_scaling.h"
#include "app/memory_budget.h"
#include "app/options.h"
#include "app/output_files.h"
#include "app/partial_render_file.h"
#include "app/run_identity.h"
#include "app/sweep.h"
#include "core/error.h"
#include "lens_files/lens_file.h"
#include "optics/lens_analysis.h"
#include "optics/lens_system.h"
#include "support/input_error.h"

namespace lr {
namespace {

using test::error_of;

TEST(SweepSpec, SingleNumberListAndRange) {
  EXPECT_EQ(parse_sweep_spec("--film", "36.36"), std::vector<double>{36.36});
  EXPECT_EQ(parse_sweep_spec("--film", "36.15, 36.36,36.60"), (std::vector<double>{36.15, 36.36, 36.60}));
  const auto r = parse_sweep_spec("--film", "36.0:36.8:9");
  ASSERT_EQ(r.size(), 9u);
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(r[size_t(i)], 36.0 + 0.1 * i, 1e-12);
  EXPECT_EQ(r.back(), 36.8);  // the stop value exactly
}

TEST(SweepSpec, BadSpecsNameTheOption) {
  for (const char* spec : {"", "  ", "abc", "36,", ",36", "36,,37", "1:2", "1:2:3:4", "36.8:36.0:9", "36:36:3",
                           "36:37:0", "36:37:-2", "36:37:2.5", "36:37:x", "0", "-1", "2,2", "nan", "inf", "1e400"}) {
    const std::string message = error_of([&] { parse_sweep_spec("--aperture", spec); });
    EXPECT_EQ(message.rfind("--aperture: ", 0), 0u) << "spec '" << spec << "' gave '" << message << "'";
  }
  EXPECT_NE(error_of([] { parse_sweep_spec("--film", "36.8:36.0:9"); }).find("reversed"), std::string::npos);
  EXPECT_NE(error_of([] { parse_sweep_spec("--film", "36:37:0"); }).find("count"), std::string::npos);
  EXPECT_NE(error_of([] { parse_sweep_spec("--film", "abc"); }).find("not a number"), std::string::npos);
  EXPECT_NE(error_of([] { parse_sweep_spec("--film", ""); }).find("empty"), std::string::npos);
}

TEST(SweepSpec, AnAxisCanAllowOtherValues) {
  // An axis whose values may be zero or negative (e.g. an angle) passes its own check.
  const SweepValueCheck any = [](const std::string&, double) {};
  EXPECT_EQ(parse_sweep_spec("--angle", "-10:10:3", any), (std::vector<double>{-10, 0, 10}));
  EXPECT_NE(error_of([] { parse_sweep_spec("--film", "-10:10:3"); }).find("positive"), std::string::npos);
  EXPECT_NE(error_of([&] { parse_sweep_spec("--angle", "0,0", any); }).find("twice"), std::string::npos);
}

TEST(SweepGrid, CartesianProductWithNamesOfSweptAxesOnly) {
  const std::vector<SweepAxis> axes = {{"--film", "film", {36.15, 36.36, 36.6}}, {"--aperture", "ap", {17.1, 8.55}}};
  const auto grid = make_sweep_grid(axes);
  ASSERT_EQ(grid.size(), 6u);
  EXPECT_EQ(grid[0].file_suffix, "_film36.15_ap17.1");
  EXPECT_EQ(grid[1].file_suffix, "_film36.15_ap8.55");
  EXPECT_EQ(grid[5].file_suffix, "_film36.6_ap8.55");
  EXPECT_EQ(*grid[3].value("--film"), 36.36);
  EXPECT_EQ(*grid[3].value("--aperture"), 8.55);
  EXPECT_FALSE(grid[3].value("--focus") || grid[3].value("--fstop"));

  // A one-value axis is set but not part of the names.
  const auto single = make_sweep_grid({{"--fstop", "f", {2.8}}, {"--focus", "focus", {1, 2}}});
  ASSERT_EQ(single.size(), 2u);
  EXPECT_EQ(single[1].file_suffix, "_focus2");
  EXPECT_EQ(*single[1].value("--fstop"), 2.8);
  EXPECT_EQ(make_sweep_grid({}).size(), 1u);
  EXPECT_EQ(make_sweep_grid({}).front().file_suffix, "");
}

// A render option either changes the samples (then shards and checkpoints of runs that differ
// in it must not mix) or it does not; every option must be classified (run_identity.cpp).
TEST(RunIdentity, EveryRenderOptionIsInOrOutOfTheIdentity) {
  CLI::App app;
  RenderOptions options;
  add_render_options(app, options);
  std::vector<std::string> known = identity_option_names();
  for (const auto& n : non_identity_option_names()) known.push_back(n);
  int checked = 0;
  for (const CLI::Option* option : app.get_options()) {
    if (option->get_positional() || option->get_name() == "--help") continue;
    const std::string name = "--" + option->get_lnames().front();
    EXPECT_NE(std::find(known.begin(), known.end(), name), known.end()) << name << " is neither in nor out of the run identity";
    ++checked;
  }
  EXPECT_GT(checked, 30);
}

TEST(RunIdentity, DifferenceNamesTheFirstDifferingField) {
  const RunIdentity a = make_run_identity({{"--spp", "16"}, {"--seed", "1"}, {"version", "0.1"}});
  const RunIdentity b = make_run_identity({{"version", "0.1"}, {"--seed", "2"}, {"--spp", "16"}});
  EXPECT_EQ(describe_difference(a, "a", a, "a2"), std::nullopt);
  EXPECT_EQ(describe_difference(a, "a", b, "b"), "--seed (1 in a, 2 in b)");
  const RunIdentity c = make_run_identity({{"--spp", "16"}, {"version", "0.1"}});
  EXPECT_EQ(describe_difference(a, "a", c, "c"), "--seed (1 in a, (absent) in c)");
  EXPECT_NE(a.hash, b.hash);
  EXPECT_EQ(a.hash, make_run_identity(a.fields).hash);
}

TEST(ShardRange, ShardsTileTheSamplesInOrder) {
  for (const int spp : {1, 7, 16, 4096})
    for (const int n : {1, 2, 3, 7, 64}) {
      if (n > spp) continue;
      uint32_t next = 0;
      for (int k = 1; k <= n; ++k) {
        const SampleRange r = shard_range(k, n, spp);
        EXPECT_EQ(r.begin, next);
        EXPECT_GE(r.count(), uint32_t(spp / n));
        EXPECT_LE(r.count(), uint32_t(spp / n + 1));
        next = r.end;
      }
      EXPECT_EQ(next, uint32_t(spp));
    }
}

TEST(SweepGrid, NamesStayDistinctForCloseValues) {
  const auto names = format_distinct_values({36.0001, 36.0002, 36.0003});
  EXPECT_EQ(names, (std::vector<std::string>{"36.0001", "36.0002", "36.0003"}));
}

TEST(OutputPaths, BaseGetsExrAndPngAnExtensionOneFile) {
  EXPECT_EQ(output_paths_for("out/dof", ""), (std::vector<std::string>{"out/dof.exr", "out/dof.png"}));
  EXPECT_EQ(output_paths_for("out/dof", "_film36.36"),
            (std::vector<std::string>{"out/dof_film36.36.exr", "out/dof_film36.36.png"}));
  EXPECT_EQ(output_paths_for("out/dof.tif", "_ap8.55"), std::vector<std::string>{"out/dof_ap8.55.tif"});
  EXPECT_EQ(output_paths_for("out/run.v2", ""), (std::vector<std::string>{"out/run.v2.exr", "out/run.v2.png"}));
  EXPECT_EQ(output_base("a/b.HDR"), "a/b");
}

TEST(ContactSheet, LayoutThumbnailsAndLabels) {
  ImageRgb a(64, 32), b(64, 32);
  for (auto& p : a.pixels) p = {0.25f, 0.25f, 0.25f};
  for (auto& p : b.pixels) p = {0.5f, 0.5f, 0.5f};
  ContactSheetLayout layout;
  layout.columns = 2;
  layout.max_thumbnail_width_px = 32;  // halves the images
  layout.padding_px = 4;
  layout.background = 0;
  const ImageRgb sheet = make_contact_sheet({{&a, {"A"}}, {&b, {"B"}}}, 2.0f, layout);
  // Cells: max(32 px thumbnail, 5 px label) + 4 padding; one label line of 9 + 2 px.
  EXPECT_EQ(sheet.width, 2 * (32 + 4) + 4);
  EXPECT_EQ(sheet.height, 16 + 11 + 4 + 4);
  // Thumbnail pixels are the mean of 2x2 source pixels times the exposure.
  EXPECT_FLOAT_EQ(sheet.at(4, 4).x, 0.5f);
  EXPECT_FLOAT_EQ(sheet.at(4 + 36 + 31, 4 + 15).x, 1.0f);
  EXPECT_FLOAT_EQ(sheet.at(2, 2).x, 0.0f);  // margin
  // Each label has lit pixels in its own cell, below the thumbnail and nowhere else.
  auto lit = [&](int x0, int x1, int y0, int y1) {
    int n = 0;
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) n += sheet.at(x, y).x == 1.0f;
    return n;
  };
  EXPECT_GT(lit(4, 4 + 32, 4 + 16, 4 + 16 + 11), 5);
  EXPECT_GT(lit(40, 40 + 32, 4 + 16, 4 + 16 + 11), 5);
  EXPECT_EQ(lit(4, 4 + 32, 0, 4 + 16), 0);
}

TEST(ContactSheet, GlyphsDifferAndUnknownCharactersShowABox) {
  auto render = [](const std::string& text) {
    ImageRgb img(12, 7);
    draw_text(img, 0, 0, text, Rgb{1, 1, 1});
    std::vector<float> v;
    for (const auto& p : img.pixels) v.push_back(p.x);
    return v;
  };
  EXPECT_NE(render("1"), render("7"));
  EXPECT_EQ(render("m"), render("M"));  // lower case is drawn upper case
  const auto box = render("~");
  // A hollow 5x7 box: 5 + 5 + 2 * 5 lit pixels.
  int lit = 0;
  for (const float f : box) lit += f == 1.0f;
  EXPECT_EQ(lit, 20);
  EXPECT_EQ(text_width_px("AB"), 11);
}

TEST(SweepSpec, SeriesHaveAtMostTenThousandImages) {
  EXPECT_EQ(parse_sweep_spec("--film", "36:37:10000").size(), 10000u);
  const std::string range = error_of([] { parse_sweep_spec("--film", "36:36.01:1000000"); });
  EXPECT_EQ(range, "--film: a range of 1000000 values is more than a series may have (10000 images)");
  std::string list = "1";
  for (int i = 2; i <= 10001; ++i) list += "," + std::to_string(i);
  EXPECT_NE(error_of([&] { parse_sweep_spec("--aperture", list); }).find("more than a series may have"), std::string::npos);
  // A grid's size is its product: 200 x 100 images.
  std::vector<double> film(200), aperture(100);
  for (size_t i = 0; i < film.size(); ++i) film[i] = 36 + 0.001 * double(i);
  for (size_t i = 0; i < aperture.size(); ++i) aperture[i] = 1 + 0.1 * double(i);
  const std::string grid = error_of([&] { make_sweep_grid({{"--film", "film", film}, {"--aperture", "ap", aperture}}); });
  EXPECT_EQ(grid.rfind("--aperture: the series would have 20000 images", 0), 0u) << grid;
}

TEST(SweepSpec, InfinityWhereTheValueCheckTakesIt) {
  const auto focus = parse_sweep_spec("--focus", "1, inf", check_sweep_value_distance);
  ASSERT_EQ(focus.size(), 2u);
  EXPECT_TRUE(std::isinf(focus[1]));
  EXPECT_NE(error_of([] { parse_sweep_spec("--film", "1,inf"); }).find("positive numbers"), std::string::npos);
  EXPECT_NE(error_of([] { parse_sweep_spec("--focus", "1:inf:3", check_sweep_value_distance); }).find("not a number"),
            std::string::npos);
}

TEST(TotalWork, SamplesThatOverflow64BitsAreAnError) {
  EXPECT_EQ(total_camera_samples(16, 640, 426, 3), 16u * 640u * 426u * 3u);
  const std::string message = error_of([] { total_camera_samples(uint64_t(1) << 40, 1 << 20, 1 << 10, 1); });
  EXPECT_EQ(message.rfind("--spp: spp x pixels x images (1099511627776 x 1048576 x 1024 x 1) does not fit in 64 bits", 0),
            0u)
      << message;
}

TEST(MemoryBudget, FilmSumsAndImageGrowWithThePixels) {
  const RenderMemoryEstimate e = estimate_render_memory(12000, 12000);
  EXPECT_EQ(e.film_sums_bytes, uint64_t(144'000'000) * 64);  // four 128-bit sums per pixel
  EXPECT_EQ(e.image_bytes, uint64_t(144'000'000) * 36);      // float RGB, three times
  EXPECT_EQ(estimate_render_memory(1, 1).pupil_tables_bytes, e.pupil_tables_bytes);
}

TEST(MemoryBudget, CgroupLimitFiles) {
  EXPECT_EQ(parse_cgroup_memory_limit("6442450944\n"), uint64_t(6442450944));
  EXPECT_EQ(parse_cgroup_memory_limit("max\n"), std::nullopt);                   // v2: none
  EXPECT_EQ(parse_cgroup_memory_limit("9223372036854771712\n"), std::nullopt);  // v1: none
  EXPECT_EQ(parse_cgroup_memory_limit(""), std::nullopt);
  EXPECT_EQ(parse_cgroup_memory_limit("12 GB"), std::nullopt);
}

TEST(MemoryBudget, CgroupLimitIsTheTightestOnTheWayUp) {
  namespace fs = std::filesystem;
  const fs::path root = fs::temp_directory_path() / ("lensrender_cgroup_" + std::to_string(::getpid()));
  fs::remove_all(root);
  const auto put = [&](const fs::path& file, const std::string& text) {
    fs::create_directories((root / file).parent_path());
    std::ofstream(root / file) << text;
  };
  // v2, as under Slurm: the job's limit, a step without its own.
  put("system.slice/job_7/memory.max", "6442450944\n");
  put("system.slice/job_7/step_0/memory.max", "max\n");
  const auto v2 = find_cgroup_memory_limit("0::/system.slice/job_7/step_0\n", root.string());
  ASSERT_TRUE(v2);
  EXPECT_EQ(v2->bytes, uint64_t(6442450944));
  EXPECT_FALSE(v2->counts_address_space);
  EXPECT_NE(v2->name.find("job_7/memory.max"), std::string::npos) << v2->name;
  // v1: the memory controller's hierarchy, beside others; the root without a limit.
  put("memory/memory.limit_in_bytes", "9223372036854771712\n");
  put("memory/slurm/job_8/memory.limit_in_bytes", "4294967296\n");
  const auto v1 = find_cgroup_memory_limit("12:cpu,cpuacct:/slurm/job_8\n4:memory:/slurm/job_8\n", root.string());
  ASSERT_TRUE(v1);
  EXPECT_EQ(v1->bytes, uint64_t(4294967296));
  // A container sees its own cgroup as "/": the root's file.
  put("memory.max", "1073741824\n");
  const auto container = find_cgroup_memory_limit("0::/\n", root.string());
  ASSERT_TRUE(container);
  EXPECT_EQ(container->bytes, uint64_t(1073741824));
  EXPECT_FALSE(find_cgroup_memory_limit("0::/\n", (root / "absent").string()));
  fs::remove_all(root);
}

}  // namespace
}  // namespace lr

namespace lr {
namespace {

// --efl / --lens-scale (issue 23): the scaled prescription's paraxial EFL is the one asked
// for, its f-number the file's, and an asphere's sag scales with it (z'(F r) = F z(r)).
TEST(LensScaling, EflScalesThePrescriptionToTheFocalLengthAsked) {
  for (const char* file : {"lenses/dgauss.50mm.dat", "lenses/zemax/even_asphere_50mm.zmx"}) {
    const LensPrescription p = load_lens_file(std::string(LR_SOURCE_DIR) + "/" + file);
    const ParaxialProperties before = compute_paraxial_properties(LensSystem(p, 1.0));
    for (const double efl : {1.0, 35.0, 100.0, 850.0}) {
      const LensPrescription scaled = scale_prescription(p, scale_for_efl(p, efl));
      const ParaxialProperties after = compute_paraxial_properties(LensSystem(scaled, 1.0));
      EXPECT_NEAR(after.efl_mm, efl, 1e-6 * std::max(1.0, efl)) << file;
      EXPECT_NEAR(after.f_number_open, before.f_number_open, 1e-9 * before.f_number_open) << file;
    }
    const LensPrescription twice = scale_prescription(p, 2.0);
    for (size_t i = 0; i < p.surfaces.size(); ++i) {
      const double h = 0.3 * p.surfaces[i].aperture_diameter_mm / 2;
      EXPECT_NEAR(surface_shape_of(twice.surfaces[i]).sag_toward_film_mm(2 * h),
                  2 * surface_shape_of(p.surfaces[i]).sag_toward_film_mm(h), 1e-9 * (1 + h))
          << file << " surface " << i;
    }
  }
}

}  // namespace
}  // namespace lr
