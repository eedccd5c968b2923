#include "app/lens_tool_options.h"

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>

#include "app/aperture_mask.h"
#include "core/error.h"
#include "io/output_file.h"
#include "lens_files/lens_file.h"
#include "optics/lens_analysis.h"
#include "pupils/exit_pupil.h"

namespace lr {

namespace fs = std::filesystem;

void add_lens_file_options(CLI::App* cmd, LensToolOptions* o) {
  cmd->add_option("LENS", o->lens, "lens file, or the name of a shipped lens (dgauss, wide.22mm, ...)")->required();
  cmd->add_option("--lens-format", o->format,
                  "file format: auto (by extension: .zmx Zemax, .json JSON; else the tables), pbrt, axpos (Kolb), iset, "
                  "zemax or json")
      ->check(CLI::IsMember({"auto", "pbrt", "axpos", "iset", "zemax", "json"}))
      ->capture_default_str();
  cmd->add_flag("--verbose", o->verbose, "list on stderr what the lens reader skipped (keywords of a .zmx file that do not change the optics)");
}

void add_lens_tool_options(CLI::App* cmd, LensToolOptions* o) {
  add_lens_file_options(cmd, o);
  cmd->add_option("--aperture", o->aperture_mm, "aperture stop diameter, mm; default: fully open");
  cmd->add_option_function<int>("--blades", [o](int n) { o->blades = n; },
                                "iris blades N >= 3 (0: circular stop), with the area of the --aperture circle");
  cmd->add_option_function<double>("--blade-rotation", [o](double d) { o->blade_rotation_deg = d; },
                                   "iris rotation, degrees counter-clockwise seen from the film; 0: a corner up");
  cmd->add_option_function<double>("--blade-curvature", [o](double c) { o->blade_curvature = c; },
                                   "blade edges: 0 straight ... 1 circle");
  cmd->add_option("--aperture-mask", o->aperture_mask,
                  "transmission mask over the stop: grey image file, or star, pentagon, square, gaussian")
      ->check(aperture_mask_value());
}

void add_wavelength_option(CLI::App* cmd, LensToolOptions* o) {
  cmd->add_option("--wavelength", o->wavelength_nm,
                  "wavelength for the paraxial data and the focus, nm (300-2500); default: the d line, 587.6 nm")
      ->default_str("587.5618");
}

void check_tool_film_clears_rear(const LensToolOptions& o, const LensSystem& lens) {
  check_rear_rim_clears_film(lens, o.film_mm != 0 ? "--film" : "");
}

void print_skipped_keywords(const LensPrescription& lens, std::ostream& out) {
  if (lens.skipped.empty()) return;
  // The lines are the file's: escaped, so that no byte of it acts on the terminal.
  out << printable_inline(lens.path) << ": skipped " << lens.skipped.size()
      << " keyword lines that do not change the optics:\n";
  for (const std::string& s : lens.skipped) out << "  " << printable_inline(s) << "\n";
}

LensSystem open_lens_for_tool(const LensToolOptions& o, InfinityFocus infinity_focus) {
  return make_tool_lens(load_tool_prescription(o), o, infinity_focus);
}

LensPrescription load_tool_prescription(const LensToolOptions& o) {
  LensPrescription prescription = load_lens_file(resolve_lens_path(o.lens), lens_file_format_from_name(o.format));
  for (const std::string& w : prescription.warnings) std::fprintf(stderr, "warning: %s\n", printable_message(w).c_str());
  if (o.verbose) print_skipped_keywords(prescription, std::cerr);
  return prescription;
}

LensSystem make_tool_lens(LensPrescription prescription, const LensToolOptions& o, InfinityFocus infinity_focus) {
  if (!(o.wavelength_nm >= 300 && o.wavelength_nm <= 2500))
    throw InputError::for_option("--wavelength", "give a wavelength from 300 to 2500 nm, found " + std::to_string(o.wavelength_nm));
  // LensSystem rejects a negative or too large stop and a negative film distance itself,
  // naming --aperture and --film.
  std::optional<double> stop;
  if (o.aperture_mm != 0) stop = o.aperture_mm;
  const std::optional<double> file_film_mm = file_film_distance_mm(prescription);
  LensSystem lens(std::move(prescription), o.film_mm != 0 ? o.film_mm : file_film_mm.value_or(1.0), stop);
  if (o.film_mm == 0 && !file_film_mm) {
    const double infinity_mm = infinity_focus_film_distance(lens.at_wavelength(o.wavelength_nm));
    if (infinity_mm > 0)
      lens.set_film_distance_mm(infinity_mm);
    else if (infinity_focus == InfinityFocus::Required)
      throw InputError::for_option("--film", "this lens has no real infinity focus (BFD " + std::to_string(infinity_mm) +
                                                 " mm): give --film");
  }
  if ((o.blade_rotation_deg || o.blade_curvature) && !o.blades)
    throw InputError::for_option(o.blade_rotation_deg ? "--blade-rotation" : "--blade-curvature", "needs --blades");
  if (o.blades || !o.aperture_mask.empty())
    lens.set_iris({.blades = o.blades.value_or(0),
                   .rotation_deg = o.blade_rotation_deg.value_or(0.0),
                   .curvature = o.blade_curvature.value_or(0.0)},
                  o.aperture_mask.empty() ? nullptr : load_aperture_mask(o.aperture_mask));
  return lens;
}

void check_tool_output(const LensToolOptions& o, const std::string& output, const char* option) {
  std::error_code ec;
  if (fs::exists(output, ec) && fs::equivalent(resolve_lens_path(o.lens), output, ec))
    throw InputError::for_option(option, "'" + output + "' is the lens file being read");
  try {
    check_output_writable(output);
  } catch (const InputError& e) {
    throw InputError::for_option(option, e.what());
  }
}

// The render's output code (io/output_file.h), so that a device, FIFO or symbolic link given
// as -o is written through and never replaced, and a full disk is an error (issue 25).
void write_tool_output(const std::string& path, const std::string& text, const char* option) {
  try {
    write_output_file(path, text);
  } catch (const InputError& e) {
    throw InputError::for_option(option, e.what());
  }
}

}  // namespace lr
