#include "app/lens_tool_options.h"

#include <optional>
#include <string>

#include "core/error.h"
#include "lens/lens_analysis.h"
#include "lens/lens_file.h"

namespace lr {

void add_lens_tool_options(CLI::App* cmd, LensToolOptions* o) {
  cmd->add_option("LENS", o->lens, "lens file, or the name of a shipped lens (dgauss, wide.22mm, ...)")->required();
  cmd->add_option("--lens-format", o->format, "file format: auto, pbrt, axpos (Kolb) or iset")
      ->check(CLI::IsMember({"auto", "pbrt", "axpos", "iset"}))
      ->capture_default_str();
  cmd->add_option("--aperture", o->aperture_mm, "aperture stop diameter, mm; default: fully open");
}

void add_wavelength_option(CLI::App* cmd, LensToolOptions* o) {
  cmd->add_option("--wavelength", o->wavelength_nm,
                  "wavelength for the paraxial data and the focus, nm (300-2500); default: the d line, 587.6 nm")
      ->default_str("587.5618");
}

LensSystem open_lens_for_tool(const LensToolOptions& o, InfinityFocus infinity_focus) {
  if (!(o.wavelength_nm >= 300 && o.wavelength_nm <= 2500))
    throw InputError::for_option("--wavelength", "give a wavelength from 300 to 2500 nm, found " + std::to_string(o.wavelength_nm));
  // LensSystem rejects a negative or too large stop and a negative film distance itself,
  // naming --aperture and --film.
  std::optional<double> stop;
  if (o.aperture_mm != 0) stop = o.aperture_mm;
  LensSystem lens(load_lens_file(resolve_lens_path(o.lens), lens_file_format_from_name(o.format)),
                  o.film_mm != 0 ? o.film_mm : 1.0, stop);
  if (o.film_mm == 0) {
    const double infinity_mm = infinity_focus_film_distance(lens.at_wavelength(o.wavelength_nm));
    if (infinity_mm > 0)
      lens.set_film_distance_mm(infinity_mm);
    else if (infinity_focus == InfinityFocus::Required)
      throw InputError::for_option("--film", "this lens has no real infinity focus (BFD " + std::to_string(infinity_mm) +
                                                 " mm): give --film");
  }
  return lens;
}

}  // namespace lr
