// Issue 25 through the built executable: every place that repeats a piece of user input
// (messages and warnings, `lens info` text and JSON, SVG drawings, EXR and PNG metadata, the
// stats file, the summary lines) shows its control bytes as \xNN or escapes them as its
// format requires, whatever bytes the input holds: terminal escapes (ESC ]0; retitles the
// terminal, ESC [2J clears it), a newline that would start a line the input wrote, a NUL.
// And the even asphere whose rear surface bulges past the film (tests/fuzz/regressions) is an
// error at the lens file's rear surface, not an internal check.
#include <cstdio>

#include "cli/cli_support.h"

using namespace lr_cli_test;

namespace {

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// No byte that acts on a terminal: C0 controls other than newline and tab, DEL, the C1
// controls in UTF-8 (U+0080..U+009F, 0xc2 0x80..0x9f).
bool has_raw_control_bytes(const std::string& s) {
  for (size_t i = 0; i < s.size(); ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    if ((c < 0x20 && c != '\n' && c != '\t') || c == 0x7f) return true;
    if (c == 0xc2 && i + 1 < s.size() && static_cast<unsigned char>(s[i + 1]) <= 0x9f) return true;
  }
  return false;
}

// The input's forged line: a newline inside it would put this at the start of a line.
const std::string kForged = "lensrender: fake";
bool has_forged_line(const std::string& s) { return s.rfind(kForged, 0) == 0 || contains(s, "\n" + kForged); }

// 1-based line of the first line of `text` that starts with `start` (after indentation),
// searched from the end when `last`.
int line_of(const std::string& text, const std::string& start, bool last) {
  std::istringstream in(text);
  int n = 0, found = 0;
  for (std::string line; std::getline(in, line);) {
    ++n;
    if (line.find_first_not_of(' ') != std::string::npos &&
        line.compare(line.find_first_not_of(' '), start.size(), start) == 0) {
      found = n;
      if (!last) break;
    }
  }
  return found;
}

// The message of exit_pupil.cpp's check, from "WHERE: at film ..." on: the film distance and
// the bulge, or false when the text is not that message.
bool parse_bulge_message(const std::string& err, const std::string& where, int line, double* film_mm,
                         double* bulge_mm) {
  const std::string prefix = "lensrender: " + where + ": at film ";
  if (err.rfind(prefix, 0) != 0) return false;
  int rear_line = 0, used = 0;
  double bulge_again = 0;
  const int n = std::sscanf(err.c_str() + prefix.size(),
                            "%lf mm the rear surface (line %d), an even asphere, bulges %lf mm toward the film inside "
                            "its clear aperture, up to or past the film plane: the film must be more than %lf mm from "
                            "the rear vertex\n%n",
                            film_mm, &rear_line, bulge_mm, &bulge_again, &used);
  return n == 4 && rear_line == line && bulge_again == *bulge_mm && prefix.size() + size_t(used) == err.size();
}

class CliEchoes : public Cli {
 protected:
  // A regression input of fuzz_lens_file without its first byte (which picks the format).
  std::string regression_lens(const std::string& name) const {
    return read_file(kSourceDir + "/tests/fuzz/regressions/lens_file/" + name).substr(1);
  }
};

TEST_F(CliEchoes, AsphereBulgingPastTheFilmIsAnErrorAtTheRearSurface) {
  // Both files: a plano-convex front (R 10 mm, n 1.5, 5 mm thick: EFL 20 mm, back focus
  // 20 - 5 / 1.5 = 16.667 mm) and a flat rear even asphere A4 r^4 + A6 r^6 with A6 = -A4 / a^2
  // (0 at the rim a = 8 mm), which reaches 4 A4 a^4 / 27 = 30.34 mm toward the film at
  // r^2 = 2 a^2 / 3: its middle crosses every film closer than that, its rim none. It hit
  // `exit_pupil.cpp:59: check failed: z_near > 0.0` (issue 25).
  const double a = 8, a4 = 0.05, bulge_mm = 4 * a4 * a * a * a * a / 27, back_focus_mm = 20 - 5 / 1.5;
  const std::string json = regression_lens("json-asphere-bulging-past-the-film.json");
  const std::string zmx = regression_lens("zemax-evenasph-bulging-past-the-film.zmx");
  write_file(m_dir / "input_bulge.json", json);
  write_file(m_dir / "input_bulge.zmx", zmx);
  const int json_line = line_of(json, "{", true), zmx_line = line_of(zmx, "SURF 2", false);
  ASSERT_GT(json_line, 0);
  ASSERT_GT(zmx_line, 0);
  struct Case {
    std::string args, where;
    int line;
    double film_lo, film_hi;  // where the film is: the infinity focus, the .zmx image surface, 10 m focus, --film
  };
  const Case cases[] = {
      // lens info: the JSON lens at its infinity focus, the .zmx at its image surface (DISZ 10).
      {"lens info input_bulge.json", "input_bulge.json:" + std::to_string(json_line), json_line, back_focus_mm - 0.01,
       back_focus_mm + 0.01},
      {"lens info input_bulge.zmx", "input_bulge.zmx:" + std::to_string(zmx_line), zmx_line, 10, 10},
      {"lens plot input_bulge.json --what bokeh -o bokeh.svg", "input_bulge.json:" + std::to_string(json_line),
       json_line, back_focus_mm - 0.01, back_focus_mm + 0.01},
      // The render focuses 10 m away by default (f^2 / 10 m = 0.04 mm behind the back focus).
      {"scene.gltf --lens input_bulge.json -o r.exr" + kTiny, "input_bulge.json:" + std::to_string(json_line),
       json_line, back_focus_mm + 0.02, back_focus_mm + 0.06},
      {"scene.gltf --lens input_bulge.zmx -o r.exr" + kTiny, "input_bulge.zmx:" + std::to_string(zmx_line), zmx_line,
       10, 10},
      // A film the user put there is the option's fault.
      {"lens info input_bulge.zmx --film 20", "--film", zmx_line, 20, 20},
      {"scene.gltf --lens input_bulge.json --film 25 -o r.exr" + kTiny, "--film", json_line, 25, 25},
      {"scene.gltf --lens input_bulge.json --focus 2 -o r.exr" + kTiny, "--focus", json_line, back_focus_mm,
       back_focus_mm + 0.3},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.args);
    const RunResult r = run(c.args, "timeout 120");
    EXPECT_EQ(r.exit_code, 2) << r.err;
    double film_mm = 0, found_bulge_mm = 0;
    ASSERT_TRUE(parse_bulge_message(r.err, c.where, c.line, &film_mm, &found_bulge_mm)) << r.err;
    EXPECT_GE(film_mm, c.film_lo);
    EXPECT_LE(film_mm, c.film_hi);
    // The reported bulge bounds the sag over the aperture (sampled, widened by a margin).
    EXPECT_GE(found_bulge_mm, bulge_mm);
    EXPECT_LE(found_bulge_mm, bulge_mm + 0.5);
    EXPECT_TRUE(outputs().empty()) << "refused before the render";
  }
  // A film beyond the bulge works.
  const RunResult far = run("lens info input_bulge.zmx --film 31 --field-rays 64");
  EXPECT_EQ(far.exit_code, 0) << far.err;
}

// A JSON lens whose comment carries a clear screen, a NUL and a CSI, under a file name (the
// lens's name is its stem) with a title change, a newline and a forged line.
class CliEvilLens : public Cli {
 protected:
  void SetUp() override {
    Cli::SetUp();
    write_file(m_dir / "input_evil.tmpl",
               R"({"format": "lensrender-lens", "version": 1,
 "comments": [" c\u001b[2J\u0000nul\u009b"],
 "surfaces": [
  {"radius_mm": 0, "thickness_mm": 2, "ior": 1, "semi_aperture_mm": 5, "stop": true},
  {"radius_mm": 50, "thickness_mm": 5, "ior": 1.5168, "semi_aperture_mm": 10},
  {"radius_mm": -50, "thickness_mm": 45, "ior": 1, "semi_aperture_mm": 10}]}
)");
    // The shell makes the name.
    ASSERT_EQ(run_shell("cp input_evil.tmpl " + kLensArg), 0);
  }
  int run_shell(const std::string& command) const {
    return std::system(("cd '" + m_dir.string() + "' && " + command).c_str());
  }
  const std::string kLensArg = "\"$(printf 'input_evil\\033]0;owned\\007\\nlensrender: fake.json')\"";
  const std::string kName = "input_evil\\x1b]0;owned\\x07\\x0alensrender: fake";
  const std::string kFile = kName + ".json";
};

TEST_F(CliEvilLens, LensInfoTextAndJson) {
  const RunResult text = run("lens info " + kLensArg + " --field-rays 0");
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_FALSE(has_raw_control_bytes(text.out)) << text.out;
  EXPECT_FALSE(has_forged_line(text.out)) << text.out;
  EXPECT_TRUE(contains(text.out, "lens " + kName + " (" + kFile + ", json format")) << text.out.substr(0, 300);
  EXPECT_TRUE(contains(text.out, "  # c\\x1b[2J\\x00nul\\xc2\\x9b\n")) << text.out.substr(0, 400);
  const RunResult json = run("lens info " + kLensArg + " --field-rays 0 --json");
  ASSERT_EQ(json.exit_code, 0) << json.err;
  EXPECT_FALSE(has_raw_control_bytes(json.out));
  EXPECT_TRUE(contains(json.out, R"("name": "input_evil\u001b]0;owned\u0007\nlensrender: fake", )"
                                 R"("path": "input_evil\u001b]0;owned\u0007\nlensrender: fake.json")"))
      << json.out.substr(0, 300);
  const RunResult focus = run("lens focus " + kLensArg + " --film 50");
  ASSERT_EQ(focus.exit_code, 0) << focus.err;
  EXPECT_TRUE(contains(focus.out, "mm focuses " + kName + " at ")) << focus.out;
  EXPECT_FALSE(has_raw_control_bytes(focus.out));
}

TEST_F(CliEvilLens, DrawingIsValidXml) {
  const RunResult r = run("lens draw " + kLensArg + " -o d.svg");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_FALSE(has_raw_control_bytes(r.out));
  EXPECT_FALSE(has_forged_line(r.out)) << r.out;
  EXPECT_TRUE(contains(r.out, "view of " + kName + ", film")) << r.out;
  const std::string svg = read_file(m_dir / "d.svg");
  // XML 1.0 allows no C0 control but tab, newline and return, not even as a reference.
  EXPECT_FALSE(has_raw_control_bytes(svg));
  EXPECT_FALSE(contains(svg, "&#x1b;") || contains(svg, "&#27;"));
  EXPECT_FALSE(has_forged_line(svg));
  EXPECT_TRUE(contains(svg, "<title>Cross-section of " + kName)) << svg.substr(0, 600);
}

TEST_F(CliEvilLens, RenderMetadataStatsAndSummary) {
  // The output name holds ESC [2J and a newline too.
  const RunResult r =
      run("scene.gltf --lens " + kLensArg + " -o \"$(printf 'out\\033[2J\\nx')\" --stats stats.json" + kTiny);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_FALSE(has_raw_control_bytes(r.out + r.err)) << r.out << r.err;
  EXPECT_FALSE(has_forged_line(r.out + r.err));
  EXPECT_TRUE(contains(r.out, "wrote out\\x1b[2J\\x0ax.exr")) << r.out;
  const std::string base = "out\x1b[2J\nx";
  for (const char* ext : {".exr", ".png"}) {
    SCOPED_TRACE(ext);
    ASSERT_TRUE(fs::exists(m_dir / (base + ext)));
    const ReadImage img = read_image(m_dir / (base + ext));
    EXPECT_EQ(img.str("lensrender:lens_name"), kName);
    EXPECT_EQ(img.str("lensrender:lens_file"), kFile);
    EXPECT_EQ(img.str("lensrender:scene"), "scene.gltf");
  }
  // JSON's own escapes, a valid file whatever the names hold.
  const std::string stats = read_file(m_dir / "stats.json");
  EXPECT_FALSE(has_raw_control_bytes(stats));
  EXPECT_TRUE(contains(stats, R"("lens": "input_evil\u001b]0;owned\u0007\nlensrender: fake.json")")) << stats;
  EXPECT_TRUE(contains(stats, R"("file": "out\u001b[2J\nx.exr")")) << stats;
}

TEST_F(CliEchoes, SceneNamesInWarningsAndErrors) {
  // A glTF extension name (any JSON string) in a warning, with a newline and a forged line;
  // a required one with a NUL in the error, which no longer ends the message there.
  std::string gltf = plane_gltf(3.0);
  gltf.insert(1, R"("extensionsUsed": ["EXT_evil\u001b]0;t\u0007\nlensrender: fake"], )");
  write_file(m_dir / "input_used.gltf", gltf);
  const RunResult used = run("input_used.gltf -o u.exr" + kTiny);
  EXPECT_EQ(used.exit_code, 0) << used.err;
  EXPECT_FALSE(has_raw_control_bytes(used.err));
  EXPECT_FALSE(has_forged_line(used.err)) << used.err;
  EXPECT_TRUE(contains(used.err,
                       "warning: input_used.gltf: uses extension EXT_evil\\x1b]0;t\\x07\\x0alensrender: fake, "
                       "which lensrender ignores\n"))
      << used.err;
  gltf = plane_gltf(3.0);
  gltf.insert(1, R"("extensionsUsed": ["EXT_a\u0000b"], "extensionsRequired": ["EXT_a\u0000b"], )");
  write_file(m_dir / "input_required.gltf", gltf);
  const RunResult required = run("input_required.gltf -o q.exr" + kTiny);
  EXPECT_EQ(required.exit_code, 2);
  EXPECT_EQ(required.err,
            "lensrender: input_required.gltf: requires extension EXT_a\\x00b, which lensrender does not support\n");
  // A scene file name: the no-light warning (no --env) and the summary line.
  ASSERT_EQ(std::system(("cd '" + m_dir.string() +
                         "' && cp scene.gltf \"$(printf 'input_\\033]0;t\\007\\nlensrender: fake.gltf')\"")
                            .c_str()),
            0);
  const RunResult dark =
      run("\"$(printf 'input_\\033]0;t\\007\\nlensrender: fake.gltf')\" -o dark.exr --resolution 8x8 --spp 1");
  EXPECT_EQ(dark.exit_code, 0) << dark.err;
  EXPECT_FALSE(has_raw_control_bytes(dark.err + dark.out));
  EXPECT_FALSE(has_forged_line(dark.err)) << dark.err;
  EXPECT_TRUE(contains(dark.err, "warning: input_\\x1b]0;t\\x07\\x0alensrender: fake.gltf: the scene has no light"))
      << dark.err;
  EXPECT_EQ(read_image(m_dir / "dark.exr").str("lensrender:scene"), "input_\\x1b]0;t\\x07\\x0alensrender: fake.gltf");
  // OBJ: a material name in a warning (quoted where it is made) and a texture path in an error.
  write_file(m_dir / "input_m.mtl",
             "newmtl m\x1b]0;t\x07\nKd 1 1 1\nbump b.png\nnewmtl t\nKd 1 1 1\nmap_Kd tex\x1b[2J.png\n");
  write_file(m_dir / "input_m.obj",
             "mtllib input_m.mtl\nv -1 -1 -3\nv 1 -1 -3\nv 1 1 -3\nv -1 1 -3\nusemtl m\x1b]0;t\x07\nf 1 2 3\nusemtl "
             "t\nf 1 3 4\n");
  const std::string camera = " --look-from 0,0,0 --look-at 0,0,-1";
  const RunResult obj = run("input_m.obj -o m.exr" + camera + kTiny);
  EXPECT_EQ(obj.exit_code, 2) << obj.err;
  EXPECT_FALSE(has_raw_control_bytes(obj.err)) << obj.err;
  EXPECT_TRUE(contains(obj.err, "texture file not found: ")) << obj.err;
  EXPECT_TRUE(contains(obj.err, "tex\\x1b[2J.png")) << obj.err;
  const RunResult warned = run("input_m.obj --allow-missing-textures -o m.exr" + camera + kTiny);
  EXPECT_EQ(warned.exit_code, 0) << warned.err;
  EXPECT_FALSE(has_raw_control_bytes(warned.err)) << warned.err;
  EXPECT_TRUE(contains(warned.err, "is not modelled; ignored on 1 material ('m\\x1b]0;t\\x07')")) << warned.err;
}

TEST_F(CliEchoes, DeeplyNestedGltfIsAnInputError) {
  // 50,000 nested arrays in a .gltf's extras (tests/fuzz/regressions/gltf) overflowed the
  // stack in tinygltf (exit 139, issue 25); in a .glb's JSON chunk too.
  const RunResult text =
      run("'" + kSourceDir + "/tests/fuzz/regressions/gltf/gltf-nesting-50000-levels.gltf' -o n.exr" + kTiny);
  EXPECT_EQ(text.exit_code, 2) << text.err;
  EXPECT_TRUE(contains(text.err,
                       "gltf-nesting-50000-levels.gltf:1:292: invalid glTF: nested deeper than 256 arrays and objects"))
      << text.err;
  std::string json =
      R"({"asset":{"version":"2.0"},"extras":)" + std::string(50000, '[') + std::string(50000, ']') + "}";
  json.resize((json.size() + 3) / 4 * 4, ' ');
  auto le32 = [](uint32_t v) {
    std::string s(4, '\0');
    for (int k = 0; k < 4; ++k) s[size_t(k)] = char(v >> (8 * k));
    return s;
  };
  write_file(m_dir / "input_deep.glb",
             "glTF" + le32(2) + le32(uint32_t(12 + 8 + json.size())) + le32(uint32_t(json.size())) + "JSON" + json);
  const RunResult binary = run("input_deep.glb -o n.exr" + kTiny);
  EXPECT_EQ(binary.exit_code, 2) << binary.err;
  EXPECT_EQ(binary.err, "lensrender: input_deep.glb: invalid glTF: nested deeper than 256 arrays and objects\n");
  // 256 levels are fine.
  write_file(m_dir / "input_ok.gltf",
             plane_gltf(3.0).insert(1, "\"extras\": " + std::string(255, '[') + std::string(255, ']') + ", "));
  const RunResult ok = run("input_ok.gltf -o ok.exr" + kTiny);
  EXPECT_EQ(ok.exit_code, 0) << ok.err;
}

}  // namespace
