// AOVs (issue 24, render/aov.h): each channel against what the scene or the optics says it
// must be, never against lensrender's own output.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <numbers>

#include <unistd.h>

#include "camera/camera_factory.h"
#include "camera/defocus_spot.h"
#include "lens_files/lens_file.h"
#include "lens_files/table_file.h"
#include "optics/lens_analysis.h"
#include "render/renderer.h"
#include "scene/accel.h"
#include "scene/load_scene.h"
#include "test_scenes.h"

namespace lr {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

std::shared_ptr<LensSystem> dgauss(double focus_m, double f_number) {
  auto lens = std::make_shared<LensSystem>(load_lens_file("lenses/dgauss.dat"), 50.0);
  lens->set_film_distance_mm(film_distance_for_focus(*lens, focus_m));
  lens->set_stop_diameter_mm(stop_diameter_for_f_number(*lens, f_number));
  return lens;
}

RenderSettings small_settings(int w, int h, int spp, AovSelection aovs) {
  RenderSettings rs;
  rs.width = w, rs.height = h, rs.spp = spp, rs.max_depth = 1, rs.seed = 7, rs.quiet = true, rs.threads = 2;
  rs.aovs = aovs;
  return rs;
}

// A quad facing +z (toward a camera at the origin looking down -z) through `centre`, tilted
// about the x axis by tilt_rad (its normal (0, sin t, cos t)), 2 half_size across.
void add_facing_quad(Scene& s, Vec3f centre, float half_size, float tilt_rad, int material) {
  const Vec3f a{2 * half_size, 0, 0};
  const Vec3f b = Vec3f{0, std::cos(tilt_rad), -std::sin(tilt_rad)} * (2 * half_size);
  test::add_quad(s, centre - a * 0.5f - b * 0.5f, a, b, material);
}

TEST(Aov, DepthOfAPlaneIsItsDistanceFromTheFilmAlongTheAxis) {
  // Film at the origin; a plane 2 m in front of it fills the view through the real lens.
  Scene s;
  add_facing_quad(s, {0, 0, -2}, 50, 0, test::add_material(s, test::lambertian({0.5f, 0.5f, 0.5f})));
  const Accel accel(s);
  const RealisticCamera camera =
      make_realistic_camera(Mat4::identity(), dgauss(2.0, 4), {24, 16, 43.27}, LensSampling::ExitPupil);
  const RenderResult r = render_image(accel, camera, small_settings(24, 16, 4, {.depth = true}));
  const std::vector<float> z = r.aovs.plane("Z");
  ASSERT_EQ(z.size(), 24u * 16u);
  for (const float v : z) EXPECT_NEAR(v, 2.0f, 2e-6f);
}

TEST(Aov, NormalOfATiltedPlaneIsItsNormalEverywhere) {
  Scene s;
  const float tilt = float(std::numbers::pi / 6);
  add_facing_quad(s, {0, 0, -2}, 50, tilt, test::add_material(s, test::lambertian({0.5f, 0.5f, 0.5f})));
  const Accel accel(s);
  const RealisticCamera camera =
      make_realistic_camera(Mat4::identity(), dgauss(2.0, 4), {24, 16, 43.27}, LensSampling::ExitPupil);
  const RenderResult r = render_image(accel, camera, small_settings(24, 16, 4, {.normal = true}));
  const std::vector<float> nx = r.aovs.plane("N.X"), ny = r.aovs.plane("N.Y"), nz = r.aovs.plane("N.Z");
  ASSERT_EQ(nx.size(), 24u * 16u);
  for (size_t i = 0; i < nx.size(); ++i) {
    EXPECT_NEAR(nx[i], 0.0f, 1e-6f);
    EXPECT_NEAR(ny[i], std::sin(tilt), 1e-6f);
    EXPECT_NEAR(nz[i], std::cos(tilt), 1e-6f);
  }
}

TEST(Aov, AlbedoOfATexturedQuadIsTheTexel) {
  // A 4 x 4 float texture (nearest) on a quad that fills a pinhole's view exactly: each
  // pixel centre's texel by the uv of its point (glTF: v = 0 is the texture's first row).
  Scene s;
  Texture t;
  t.path = "checker";
  t.width = 4, t.height = 4, t.channels = 3, t.nearest = true;
  for (int i = 0; i < 16; ++i) t.texels.insert(t.texels.end(), {0.05f * float(i), 1.0f - 0.05f * float(i), float(i % 3) / 3});
  s.textures.push_back(t);
  Material m = test::lambertian({1, 1, 1});
  m.base_color_texture.texture = 0;
  test::add_quad(s, {-1, -1, -1}, {2, 0, 0}, {0, 2, 0}, test::add_material(s, m));
  const Accel accel(s);
  const int w = 32, h = 32;
  const PinholeCamera camera = test::make_pinhole({0, 0, 0}, {0, 0, -1}, 1.0, w, h);
  const RenderResult r = render_image(accel, camera, small_settings(w, h, 4, {.albedo = true}));
  const std::vector<float> planes[3] = {r.aovs.plane("albedo.R"), r.aovs.plane("albedo.G"), r.aovs.plane("albedo.B")};
  int checked = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      if (x % 8 == 0 || x % 8 == 7 || y % 8 == 0 || y % 8 == 7) continue;  // pixels on a texel edge mix two
      const double u = (x + 0.5) / w, v = 1.0 - (y + 0.5) / h;
      const int texel = int(v * 4) * 4 + int(u * 4);
      for (int c = 0; c < 3; ++c)
        EXPECT_FLOAT_EQ(planes[c][size_t(y * w + x)], t.texels[size_t(texel * 3 + c)]) << x << "," << y;
      ++checked;
    }
  EXPECT_EQ(checked, 16 * 36);
}

TEST(Aov, AnAovRenderHasTheSameColourAndItsHalvesMergeExactly) {
  // The AOVs draw nothing from the sampler: the colour is the plain render's bit for bit;
  // and samples [0, 4) + [4, 8) summed are the render of [0, 8) (shards, resumes).
  Scene s;
  add_facing_quad(s, {0, 0, -1}, 0.3f, 0.4f, test::add_material(s, test::lambertian({0.7f, 0.2f, 0.2f})));
  s.environment.constant = {1, 1, 1};
  const Accel accel(s);
  const RealisticCamera camera =
      make_realistic_camera(Mat4::identity(), dgauss(0.5, 2.8), {24, 16, 43.27}, LensSampling::ExitPupil);
  AovSelection all = parse_aov_selection("all", "render");
  RenderSettings rs = small_settings(24, 16, 8, all);
  rs.max_depth = 3;
  RenderSettings plain = rs;
  plain.aovs = {};
  EXPECT_EQ(render_image(accel, camera, plain).image.pixels, render_image(accel, camera, rs).image.pixels);

  RenderState whole = make_render_state(rs, {0, 8}), first = make_render_state(rs, {0, 4}), second = make_render_state(rs, {4, 8});
  for (RenderState* state : {&whole, &first, &second}) render_passes(accel, camera, rs, *state);
  Accumulator merged = first.film.sums();
  merged.add(second.film.sums());
  EXPECT_TRUE(merged == whole.film.sums());
  EXPECT_EQ(develop_aovs(merged, whole.film.aovs()).pixels, whole.film.develop_aovs().pixels);
}

// A defocused emissive texture (the real lens mixes its texels): noise from the lens samples.
struct VarianceScene {
  static constexpr int kWidth = 24, kHeight = 16;
  Scene scene;
  std::unique_ptr<Accel> accel;
  RealisticCamera camera;
  VarianceScene() {
    Texture t;
    t.path = "emission";
    t.width = 4, t.height = 4, t.channels = 3, t.nearest = true;
    for (int i = 0; i < 16; ++i) t.texels.insert(t.texels.end(), {float(i % 2), float((i / 2) % 2), float(i % 5) / 4});
    scene.textures.push_back(t);
    Material m = test::lambertian({0, 0, 0});
    m.emissive = {1, 1, 1};
    m.emissive_texture.texture = 0;
    test::add_quad(scene, {-0.6f, -0.4f, -2}, {1.2f, 0, 0}, {0, 0.8f, 0}, test::add_material(scene, m));
    accel = std::make_unique<Accel>(scene);
    camera = make_realistic_camera(Mat4::identity(), dgauss(0.5, 2.8), {kWidth, kHeight, 43.27}, LensSampling::ExitPupil);
  }
  // The sums of `samples` camera samples per pixel; independent: one per seed, each seed
  // its own Owen scramble, merged exactly (as shards are). Otherwise one render of that spp.
  Accumulator render(int samples, uint64_t seed, bool independent) const {
    const AovSelection aovs{.variance = true, .sample_count = true};
    Accumulator sums(kWidth, kHeight, AovLayout(aovs).slots());
    for (int j = 0; j < (independent ? samples : 1); ++j) {
      RenderSettings rs = small_settings(kWidth, kHeight, independent ? 1 : samples, aovs);
      rs.seed = seed * 1000 + uint64_t(j);
      RenderState state = make_render_state(rs, {0, uint32_t(rs.spp)});
      render_passes(*accel, camera, rs, state);
      sums.add(state.film.sums());
    }
    return sums;
  }
};

// Over K renders: sum over pixels and channels of the spread s^2 of the pixel mean, and of
// the mean variance AOV; chi^2 = sum (K - 1) s^2 / sigma^2 with sigma^2 the mean AOV.
struct SpreadTest {
  double chi2_per_dof = 0, spread_over_variance = 0, dof = 0;
};
SpreadTest spread_of_renders(const VarianceScene& vs, int samples, bool independent, int k_renders) {
  const size_t n = size_t(VarianceScene::kWidth * VarianceScene::kHeight);
  std::vector<double> sum(3 * n), sum_sq(3 * n), variance(3 * n);
  const AovLayout layout({.variance = true, .sample_count = true});
  for (int k = 0; k < k_renders; ++k) {
    const Accumulator sums = vs.render(samples, uint64_t(k + 1), independent);
    const ImageRgb image = sums.develop();
    const AovImage aovs = develop_aovs(sums, layout);
    const std::vector<float> v[3] = {aovs.plane("variance.R"), aovs.plane("variance.G"), aovs.plane("variance.B")};
    const std::vector<float> spp = aovs.plane("spp");
    for (size_t i = 0; i < n; ++i) {
      EXPECT_EQ(spp[i], float(samples));
      for (int c = 0; c < 3; ++c) {
        const double value = image.pixels[i][c];
        sum[3 * i + size_t(c)] += value;
        sum_sq[3 * i + size_t(c)] += value * value;
        variance[3 * i + size_t(c)] += v[c][i] / k_renders;
      }
    }
  }
  SpreadTest t;
  double chi2 = 0, spread = 0, var = 0;
  for (size_t j = 0; j < 3 * n; ++j) {
    if (!(variance[j] > 0)) continue;
    const double mean = sum[j] / k_renders;
    const double s2 = (sum_sq[j] - k_renders * mean * mean) / (k_renders - 1);
    chi2 += (k_renders - 1) * s2 / variance[j];
    t.dof += k_renders - 1;
    spread += s2;
    var += variance[j];
  }
  t.chi2_per_dof = chi2 / t.dof;
  t.spread_over_variance = spread / var;
  return t;
}

TEST(Aov, VarianceIsTheSpreadOfRendersOfIndependentSamples) {
  // Four independent samples per pixel (four seeds merged): the variance AOV is the variance
  // of their mean. chi^2 / dof must be 1 within 8% (its standard error here is about 2% with
  // the kurtosis of 4-sample means; the mean AOV's own noise biases the per-pixel ratio by
  // about 2 / 72 upward).
  const VarianceScene vs;
  const SpreadTest t = spread_of_renders(vs, 4, true, 24);
  ASSERT_GT(t.dof, 5000);
  EXPECT_NEAR(t.chi2_per_dof, 1.0, 0.08);
  EXPECT_NEAR(t.spread_over_variance, 1.0, 0.08);
}

TEST(Aov, VarianceIsAnUpperBoundForTheScrambledSobolSamplesOfOneRender) {
  // One render's samples are an Owen-scrambled (0,2)-sequence per pixel, stratified, so its
  // pixel means vary less than independent samples' (docs/aov.md): the AOV, which assumes
  // independence, bounds their spread from above (0.65 of it measured here).
  const VarianceScene vs;
  const SpreadTest t = spread_of_renders(vs, 4, false, 24);
  EXPECT_LT(t.spread_over_variance, 0.9);
  EXPECT_GT(t.spread_over_variance, 0.3);
}

TEST(Aov, CocMatchesTheThinLensFormulaInTheParaxialLimit) {
  // A thin biconvex singlet (R = +-50 mm, n = 1.5, 1 mm thick: f = 50.3 mm) with its stop
  // right behind it at 3 mm (f/17): on the axis the blur spot of a point at d, focus at s,
  // is c = A f |d - s| / (d (s - f)), distances from the lens (Gaussian optics). 3% covers
  // the lens's thickness and the stop's 0.6 mm from its centre; 4 um more the real lens's
  // residual spot at focus (spherical aberration; the formula has none), measured below.
  const LensPrescription p = parse_lens_text("50 1 1.5 10\n-50 0.1 1 10\n0 0 0 3\n", "singlet.dat");
  auto lens = std::make_shared<LensSystem>(p, 50.0);
  const double f = compute_paraxial_properties(*lens).efl_mm, focus_from_film_m = 1.0;
  lens->set_film_distance_mm(film_distance_for_focus(*lens, focus_from_film_m));
  const double lens_centre_mm = lens->surfaces().front().vertex_z_mm - 0.5;
  const RealisticCamera camera = make_realistic_camera(Mat4::identity(), lens, {64, 64, 10}, LensSampling::RearElement);
  const DefocusSpot spot(camera);
  const double s = focus_from_film_m * 1000 - lens_centre_mm, a = 3.0;
  for (const double d_from_film_m : {0.3, 0.5, 0.7, 2.0, 5.0}) {
    const double d = d_from_film_m * 1000 - lens_centre_mm;
    const double thin_lens = a * f * std::abs(d - s) / (d * (s - f));
    const std::optional<double> c = spot.diameter_mm({0, 0, float(-d_from_film_m)});
    ASSERT_TRUE(c) << d_from_film_m;
    EXPECT_NEAR(*c, thin_lens, 0.03 * thin_lens + 0.004) << d_from_film_m << " m: " << *c << " mm, thin lens " << thin_lens;
  }
  // In focus the spot is the residual aberration only: a few micrometres at f/17.
  EXPECT_LT(*spot.diameter_mm({0, 0, -float(focus_from_film_m)}), 0.004);
}

TEST(Aov, CocIsTheDiameterOfTheDefocusDiscInTheRenderedImage) {
  // A small emitter (5 cm sphere at 20 m) through the double Gauss at f/2.8 focused at
  // 0.5 m: its rendered spot, measured by the second moment of its irradiance as the
  // equivalent uniform disc (D = 2 sqrt(2 (var x + var y)), the emitter's own image's part
  // removed), against the coc AOV at the spot's centre (the matched pinhole sees the
  // emitter there). 2%: the spot is ~60 px across, the emitter's image ~5 px.
  constexpr double kDistanceM = 20.0, kRadiusM = 0.05;
  Scene s;
  Material m = test::lambertian({0, 0, 0});
  m.emissive = {1, 1, 1};
  test::add_sphere(s, {0, 0, float(-kDistanceM)}, float(kRadiusM), test::add_material(s, m), 16, 32);
  const Accel accel(s);
  const FilmGeometry film{96, 96, 4.6};
  const auto lens = dgauss(0.5, 2.8);
  const RealisticCamera camera = make_realistic_camera(Mat4::identity(), lens, film, LensSampling::ExitPupil);
  const RenderResult r = render_image(accel, camera, small_settings(96, 96, 256, {.coc = true, .pinhole_camera = true}));
  double sw = 0, sx = 0, sy = 0, sxx = 0, syy = 0;
  for (int y = 0; y < film.height_px; ++y)
    for (int x = 0; x < film.width_px; ++x) {
      const Rgb v = r.image.at(x, y);
      const double g = (v.x + v.y + v.z) / 3, px = x + 0.5, py = y + 0.5;
      sw += g, sx += g * px, sy += g * py, sxx += g * px * px, syy += g * py * py;
    }
  const double var = sxx / sw - (sx / sw) * (sx / sw) + syy / sw - (sy / sw) * (sy / sw);
  const double px_per_mm = film.width_px / film.width_mm();
  // The emitter's in-focus image, a disc of radius f R / (d - f) (Gaussian optics), adds
  // its r^2 / 2 to the variance.
  const double f_mm = compute_paraxial_properties(*lens).efl_mm;
  const double image_radius_px = f_mm * kRadiusM * 1000 / (kDistanceM * 1000 - f_mm) * px_per_mm;
  const double measured_px = 2 * std::sqrt(2 * (var - image_radius_px * image_radius_px / 2));
  const std::vector<float> coc = r.aovs.plane("coc");
  const double coc_px = coc[size_t(48 * 96 + 48)] * px_per_mm;
  EXPECT_GT(measured_px, 40.0);
  EXPECT_NEAR(coc_px / measured_px, 1.0, 0.02) << "coc " << coc_px << " px, measured " << measured_px << " px";
  // Where the pinhole sees no surface there is no coc.
  EXPECT_EQ(coc[0], 0.0f);
}

TEST(Aov, PixelsWithoutAHitHaveInfiniteDepthAndNoIds) {
  Scene s;
  test::add_quad(s, {-0.1f, -0.1f, -1}, {0.2f, 0, 0}, {0, 0.2f, 0}, test::add_material(s, test::lambertian({1, 1, 1})));
  s.instances.back().object = 3;
  const Accel accel(s);
  const PinholeCamera camera = test::make_pinhole({0, 0, 0}, {0, 0, -1}, 1.0, 16, 16);
  const RenderResult r = render_image(accel, camera, small_settings(16, 16, 2, {.depth = true, .ids = true}));
  EXPECT_EQ(r.aovs.plane("Z")[0], kInf);
  EXPECT_EQ(r.aovs.plane("objectId")[0], -1.0f);
  EXPECT_EQ(r.aovs.plane("materialId")[0], -1.0f);
  EXPECT_NEAR(r.aovs.plane("Z")[8 * 16 + 8], 1.0f, 1e-6f);
  EXPECT_EQ(r.aovs.plane("objectId")[8 * 16 + 8], 3.0f);
  EXPECT_EQ(r.aovs.plane("materialId")[8 * 16 + 8], 0.0f);
}

// objectId and materialId are the indices the glTF file gives its nodes and materials: a
// file written here with a mesh-less parent node 0 and two children placing one quad mesh
// (node 1 "left" with material 1, node 2 "right" with material 0), loaded as users load it.
TEST(Aov, IdsAreTheGltfFilesNodeAndMaterialIndices) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("lr_aov_ids_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  // One quad in the z = 0 plane, 0.4 m across: 4 float3 positions, 6 uint16 indices.
  const float positions[12] = {-0.2f, -0.2f, 0, 0.2f, -0.2f, 0, 0.2f, 0.2f, 0, -0.2f, 0.2f, 0};
  const uint16_t indices[6] = {0, 1, 2, 0, 2, 3};
  {
    std::ofstream bin(dir / "quad.bin", std::ios::binary);
    bin.write(reinterpret_cast<const char*>(positions), sizeof positions);
    bin.write(reinterpret_cast<const char*>(indices), sizeof indices);
  }
  {
    std::ofstream gltf(dir / "ids.gltf");
    gltf << R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
      "nodes": [{"name": "group", "children": [1, 2]},
                {"name": "left", "mesh": 0, "translation": [-0.3, 0, -1]},
                {"name": "right", "mesh": 1, "translation": [0.3, 0, -1]}],
      "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 1}]},
                 {"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 0}]}],
      "materials": [{"name": "red"}, {"name": "blue"}],
      "buffers": [{"uri": "quad.bin", "byteLength": 60}],
      "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48}, {"buffer": 0, "byteOffset": 48, "byteLength": 12}],
      "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
                     "min": [-0.2, -0.2, 0], "max": [0.2, 0.2, 0]},
                    {"bufferView": 1, "componentType": 5123, "count": 6, "type": "SCALAR"}]})";
  }
  const Scene scene = load_scene((dir / "ids.gltf").string());
  std::filesystem::remove_all(dir);
  ASSERT_GE(scene.object_names.size(), 3u);
  EXPECT_EQ(scene.object_names[1], "left");
  EXPECT_EQ(scene.object_names[2], "right");
  const Accel accel(scene);
  const PinholeCamera camera = test::make_pinhole({0, 0, 0}, {0, 0, -1}, 0.6, 24, 16);
  const RenderResult r = render_image(accel, camera, small_settings(24, 16, 2, {.ids = true}));
  // The quads' centres project to x = 12 -+ 0.3 / 0.6 * 12 = 6 and 18, y = 8.
  const std::vector<float> object = r.aovs.plane("objectId");
  const std::vector<float> material = r.aovs.plane("materialId");
  EXPECT_EQ(object[8 * 24 + 6], 1.0f);
  EXPECT_EQ(material[8 * 24 + 6], 1.0f);
  EXPECT_EQ(object[8 * 24 + 18], 2.0f);
  EXPECT_EQ(material[8 * 24 + 18], 0.0f);
  EXPECT_EQ(object[8 * 24 + 12], -1.0f);  // between them: nothing
  EXPECT_EQ(object[0], -1.0f);
}

TEST(Aov, ListsAreParsedAndBadOnesRefused) {
  EXPECT_EQ(parse_aov_selection("coc,Z,spp", "render").list(), "Z,coc,spp");
  EXPECT_EQ(parse_aov_selection("all", "pinhole").list(), "Z,N,albedo,P,id,coc,variance,spp");
  EXPECT_THROW(parse_aov_selection("Z,depth", "render"), InputError);
  EXPECT_THROW(parse_aov_selection("Z,", "render"), InputError);
  EXPECT_THROW(parse_aov_selection("", "pinhole"), InputError);
  EXPECT_THROW(parse_aov_selection("Z", "thin"), InputError);
  RenderSettings rs = small_settings(4, 4, 1, {.variance = true});
  rs.integrator = Integrator::Light;
  EXPECT_THROW(make_render_state(rs, {0, 1}), InputError);
}

}  // namespace
}  // namespace lr
