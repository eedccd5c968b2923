// The render command's options: what the user typed, before validation. The same options
// are offered at the top level (`lensrender --lens ... scene.gltf`) and under the `render`
// subcommand (`lensrender render ...`), bound to one RenderOptions.
#pragma once
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "app/cli_fwd.h"

namespace lr {

struct RenderOptions {
  std::string scene;
  std::string output;           // base path or path with an image extension; "" = out/<scene stem>
  int spp = 16;
  std::string resolution = "640x426";
  std::string lens = "dgauss";
  std::string lens_format = "auto";
  double lens_scale = 1;        // every length of the prescription times this
  double efl_mm = 0;            // the prescription scaled to this paraxial EFL; 0 = as in the file
  // Sweepable (issue 5): a number, a list a,b,c, or start:stop:count; nullopt = not given
  // (an empty string given is an error, not "not given").
  std::optional<std::string> film_mm;
  std::optional<std::string> focus_m;
  std::optional<std::string> aperture_mm;
  std::optional<std::string> f_number;
  std::optional<std::string> focus_on;  // "X,Y" pixel for autofocus
  // The iris (issue 11), sweepable too.
  std::optional<std::string> blades;              // 0 (circular stop) or >= 3
  std::optional<std::string> blade_rotation_deg;  // counter-clockwise seen from the film
  std::optional<std::string> blade_curvature;     // 0 straight ... 1 circle
  std::string aperture_mask;                      // file or built-in name; "" = none
  double film_diagonal_mm = 43.27;
  std::string camera;           // glTF camera name or index
  std::string look_from, look_at, up = "0,1,0";  // "x,y,z" metres
  double scene_scale = 1.0;     // metres per scene unit (OBJ; glTF is resized)
  std::string env;              // "r,g,b", "v", or a lat-long image path
  float env_scale = 1.0f;
  bool allow_missing_textures = false;
  bool two_sided_emitters = false;  // OBJ emitters emit from both faces
  int max_depth = 5;
  uint64_t seed = 0;
  int threads = 0;
  double exposure_ev = 0;
  std::string camera_model = "realistic";
  std::string lens_sampling = "pupil";
  std::string dispersion = "auto";  // auto | on | off (issue 9)
  // Reflections inside the lens (issue 26): at most this many per ray (0 = off).
  int lens_reflections = 0;
  std::string coating = "none";     // none | single | multi | FILE: air-glass surfaces without their own
  double sensor_reflectance = 0;    // of the film plane, with lens reflections on
  std::string filter = "box";
  std::string integrator = "path";
  std::string manifold_joins = "on";
  std::string aov;                  // AOV list (render/aov.h); "" = none
  std::string aov_camera = "render";  // render | pinhole
  std::string dump_rays;
  int dump_rays_points = 5;     // film points per axis
  int dump_rays_per_point = 16;
  std::string stats_path;
  bool contact_sheet = true;
  bool quiet = false;
  // Distributed renders (docs/distributed.md).
  std::string shard;            // "K/N": samples [(K-1) spp / N, K spp / N) into BASE.shard-K-of-N.exr
  int image = 0;                // 1-based image of a series to render alone; 0 = all
  double checkpoint_s = 0;      // write the partial sums every so many seconds; 0 = never
  bool resume = false;          // continue from the checkpoint (or partial shard) of the same run
};

// Default focus distance when neither --film nor --focus nor --focus-on is given (m, from
// the film plane): the double Gauss then sits at the usage line's --film 36.36.
inline constexpr double kDefaultFocusDistanceM = 10.0;

// Adds every render option to `app`, bound to `options`.
void add_render_options(CLI::App& app, RenderOptions& options);

// The render options from arguments as a command line spells them (the Python module's
// keyword arguments): the same parser, checks and messages as `lensrender render`. Throws
// CLI::ParseError.
RenderOptions parse_render_arguments(const std::vector<std::string>& arguments);

// A count such as --image or --shards: a whole number from 1 that fits an int; its message
// says "must be positive" (CLI::PositiveNumber prints DBL_MAX as a 309-digit bound).
CLI::Validator positive_whole_number();

}  // namespace lr
