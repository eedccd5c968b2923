#include "app/run_identity.h"

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string_view>

#include "app/render_plan.h"
#include "core/error.h"
#include "lens_files/coating_file.h"
#include "optics/iris.h"

namespace lr {
namespace fs = std::filesystem;

namespace {

std::string text_of(int v) { return std::to_string(v); }
std::string text_of(uint64_t v) { return std::to_string(v); }
// The shortest text that reads back as the same value.
template <class F>
std::string shortest_text(F v) {
  char buffer[64];
  const auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, v);
  return std::string(buffer, ec == std::errc() ? end : buffer);
}
std::string text_of(double v) { return shortest_text(v); }
std::string text_of(float v) { return shortest_text(v); }

// One render option that changes the samples: its name and its value as typed (nullopt: not
// given, or a flag that is off).
struct IdentityOption {
  const char* name;
  std::function<std::optional<std::string>(const RenderOptions&)> value;
  bool is_flag = false;  // on the command line without a value
};

template <class T>
IdentityOption option(const char* name, T RenderOptions::*member) {
  return {name, [member](const RenderOptions& o) -> std::optional<std::string> { return text_of(o.*member); }};
}
IdentityOption option(const char* name, std::string RenderOptions::*member) {
  return {name, [member](const RenderOptions& o) -> std::optional<std::string> {
            if ((o.*member).empty()) return std::nullopt;
            return o.*member;
          }};
}
IdentityOption option(const char* name, std::optional<std::string> RenderOptions::*member) {
  return {name, [member](const RenderOptions& o) { return o.*member; }};
}
IdentityOption flag(const char* name, bool RenderOptions::*member) {
  return {name,
          [member](const RenderOptions& o) -> std::optional<std::string> {
            if (o.*member) return std::string("on");
            return std::nullopt;
          },
          true};
}

// Every render option that changes an image's samples. A new render option goes here, or
// into kOutsideIdentity when it does not change the samples (a test checks that every
// option is in one of the two). The scene, --lens and --env files are identified by content.
const std::vector<IdentityOption>& identity_options() {
  static const std::vector<IdentityOption> options = {
      option("--spp", &RenderOptions::spp),
      option("--resolution", &RenderOptions::resolution),
      option("--lens-format", &RenderOptions::lens_format),
      option("--lens-scale", &RenderOptions::lens_scale),
      option("--efl", &RenderOptions::efl_mm),
      option("--film", &RenderOptions::film_mm),
      option("--focus", &RenderOptions::focus_m),
      option("--aperture", &RenderOptions::aperture_mm),
      option("--fstop", &RenderOptions::f_number),
      option("--blades", &RenderOptions::blades),
      option("--blade-rotation", &RenderOptions::blade_rotation_deg),
      option("--blade-curvature", &RenderOptions::blade_curvature),
      option("--aperture-mask", &RenderOptions::aperture_mask),  // a file by content (make_run_identity)
      option("--focus-on", &RenderOptions::focus_on),
      option("--film-diag", &RenderOptions::film_diagonal_mm),
      option("--camera", &RenderOptions::camera),
      option("--look-from", &RenderOptions::look_from),
      option("--look-at", &RenderOptions::look_at),
      option("--up", &RenderOptions::up),
      option("--scene-scale", &RenderOptions::scene_scale),
      option("--env-scale", &RenderOptions::env_scale),
      flag("--allow-missing-textures", &RenderOptions::allow_missing_textures),
      flag("--two-sided-emitters", &RenderOptions::two_sided_emitters),
      option("--max-depth", &RenderOptions::max_depth),
      option("--seed", &RenderOptions::seed),
      option("--exposure", &RenderOptions::exposure_ev),
      option("--camera-model", &RenderOptions::camera_model),
      option("--lens-sampling", &RenderOptions::lens_sampling),
      option("--dispersion", &RenderOptions::dispersion),
      option("--lens-reflections", &RenderOptions::lens_reflections),
      option("--coating", &RenderOptions::coating),  // a file by content (make_run_identity)
      option("--sensor-reflectance", &RenderOptions::sensor_reflectance),
      option("--filter", &RenderOptions::filter),
      option("--integrator", &RenderOptions::integrator),
      // Only "off" changes the samples of a default run (and only bdpt's).
      {"--manifold-joins",
       [](const RenderOptions& o) -> std::optional<std::string> {
         if (o.manifold_joins == "on") return std::nullopt;
         return o.manifold_joins;
       }},
      option("--aov", &RenderOptions::aov),
      option("--aov-camera", &RenderOptions::aov_camera),
  };
  return options;
}

// Options that do not change the samples (where the files go, how fast, what else is written),
// and the three file options identified by content.
const char* const kOutsideIdentity[] = {"--output", "--threads", "--dump-rays", "--dump-rays-points",
                                        "--dump-rays-per-point", "--stats", "--no-contact-sheet", "--quiet",
                                        "--shard", "--image", "--checkpoint", "--resume",
                                        "--lens", "--env"};

// FNV-1a over the file's bytes: not for security, only to notice a changed file.
std::string content_hash(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(FileLoc{path}, "cannot read file");
  uint64_t h = 0xcbf29ce484222325ULL;
  char buffer[1 << 16];
  while (in) {
    in.read(buffer, sizeof buffer);
    for (std::streamsize i = 0; i < in.gcount(); ++i) {
      h ^= uint64_t(static_cast<unsigned char>(buffer[i]));
      h *= 0x100000001b3ULL;
    }
  }
  char hex[32];
  std::snprintf(hex, sizeof hex, "fnv1a64:%016llx", static_cast<unsigned long long>(h));
  return hex;
}

std::string absolute_path(const std::string& path) { return fs::absolute(path).lexically_normal().string(); }

}  // namespace

RunIdentity make_run_identity(std::vector<std::pair<std::string, std::string>> fields) {
  // Sorted by name: files list their attributes in an order of their own.
  std::sort(fields.begin(), fields.end());
  uint64_t h = 0xcbf29ce484222325ULL;
  for (const auto& [key, value] : fields)
    for (const std::string& s : {key, std::string("="), value, std::string("\n")})
      for (const unsigned char c : s) {
        h ^= c;
        h *= 0x100000001b3ULL;
      }
  char hex[32];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  return {std::move(fields), hex};
}

RunIdentity make_run_identity(const RenderPlan& plan) {
  const RenderOptions& o = plan.options;
  std::vector<std::pair<std::string, std::string>> fields = {{"version", LR_VERSION}};
  fields.emplace_back("scene file", content_hash(o.scene));
  // What the scene reads (buffers, textures, material libraries) by content too, named as
  // seen from the scene's folder: the same under another root (each node's copy) is the same
  // run, a texture changed between shards or before a --resume is not (issue 25). Keyed by
  // the order read (the same scene file reads them in the same order): EXR attribute names
  // are short, paths need not be.
  const fs::path scene_folder = fs::absolute(o.scene).lexically_normal().parent_path();
  for (size_t i = 0; i < plan.scene_files.size(); ++i) {
    const std::string& file = plan.scene_files[i];
    fields.emplace_back("scene input " + std::to_string(i + 1),
                        fs::absolute(file).lexically_normal().lexically_relative(scene_folder).string() + " " +
                            content_hash(file));
  }
  fields.emplace_back("--lens file", content_hash(plan.lens_path));
  if (!plan.environment.path.empty()) fields.emplace_back("--env file", content_hash(plan.environment.path));
  else fields.emplace_back("--env", o.env.empty() ? "(not given)" : o.env);
  for (const IdentityOption& option : identity_options()) {
    std::optional<std::string> value = option.value(o);
    // A mask file, like the scene, by its content: the same mask under another path (each
    // node's copy) is the same run, a changed file under the same path is not.
    if (std::string_view(option.name) == "--aperture-mask" && value && !TransmissionMask::is_builtin(*value))
      value = "file " + content_hash(*value);
    // A coating file too: two files of one name (each node's, or an edited one) are the same
    // run only when their bytes are.
    if (std::string_view(option.name) == "--coating" && value && !is_builtin_coating(*value))
      value = "file " + content_hash(*value);
    fields.emplace_back(option.name, value.value_or("(not given)"));
  }
  return make_run_identity(std::move(fields));
}

std::optional<std::string> describe_difference(const RunIdentity& a, const std::string& a_name, const RunIdentity& b,
                                               const std::string& b_name) {
  if (a.hash == b.hash && a.fields == b.fields) return std::nullopt;
  auto find = [](const RunIdentity& id, const std::string& key) -> std::string {
    for (const auto& [k, v] : id.fields)
      if (k == key) return v;
    return "(absent)";
  };
  std::vector<std::string> keys;
  for (const auto& [k, v] : a.fields) keys.push_back(k);
  for (const auto& [k, v] : b.fields)
    if (find(a, k) == "(absent)") keys.push_back(k);
  for (const std::string& key : keys) {
    const std::string va = find(a, key), vb = find(b, key);
    if (va != vb) return key + " (" + va + " in " + a_name + ", " + vb + " in " + b_name + ")";
  }
  return "the run hash (" + a.hash + " in " + a_name + ", " + b.hash + " in " + b_name + ")";
}

std::vector<std::string> render_arguments(const RenderPlan& plan) {
  const RenderOptions& o = plan.options;
  std::vector<std::string> args = {"--lens", absolute_path(plan.lens_path)};
  if (!plan.environment.path.empty()) args.insert(args.end(), {"--env", absolute_path(plan.environment.path)});
  else if (!o.env.empty()) args.insert(args.end(), {"--env", o.env});
  for (const IdentityOption& option : identity_options()) {
    const std::optional<std::string> value = option.value(o);
    if (!value) continue;
    args.push_back(option.name);
    if (!option.is_flag) args.push_back(*value);
  }
  args.push_back(absolute_path(o.scene));
  return args;
}

std::vector<std::string> identity_option_names() {
  std::vector<std::string> names;
  for (const IdentityOption& option : identity_options()) names.push_back(option.name);
  return names;
}

std::vector<std::string> non_identity_option_names() { return {std::begin(kOutsideIdentity), std::end(kOutsideIdentity)}; }

}  // namespace lr
