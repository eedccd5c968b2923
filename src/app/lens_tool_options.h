// The options every `lensrender lens ...` tool shares (LENS, --lens-format, --aperture,
// --film and the iris) and opening the lens they name, validated one way for all tools.
#pragma once
#include "app/cli_fwd.h"

#include <optional>
#include <ostream>
#include <string>

#include "optics/lens_system.h"

namespace lr {

struct LensToolOptions {
  std::string lens;  // file, or the name of a shipped lens
  std::string format = "auto";
  double aperture_mm = 0;  // stop diameter; 0: fully open
  double film_mm = 0;      // film distance; 0: infinity focus
  double wavelength_nm = kWavelengthD_nm;  // --wavelength (lens info, lens focus): infinity focus at it
  bool verbose = false;    // list the reader's skipped keywords on stderr
  // The iris (issue 11), as for rendering; nullopt: not given.
  std::optional<int> blades = std::nullopt;
  std::optional<double> blade_rotation_deg = std::nullopt;
  std::optional<double> blade_curvature = std::nullopt;
  std::string aperture_mask = "";
};

// LENS (positional, required), --lens-format, --aperture, --verbose and the iris options
// (--blades, --blade-rotation, --blade-curvature, --aperture-mask). --film is added by each tool:
// its meaning differs (`lens focus --film` asks for the focus distance of that film).
void add_lens_tool_options(CLI::App* cmd, LensToolOptions* options);
// --wavelength NM: the tool's paraxial data and focus at that wavelength (issue 9).
void add_wavelength_option(CLI::App* cmd, LensToolOptions* options);
// LENS, --lens-format and --verbose only (tools that do not trace: `lens convert`).
void add_lens_file_options(CLI::App* cmd, LensToolOptions* options);

enum class InfinityFocus {
  Required,  // no --film and no real infinity focus: an error that asks for --film
  IfReal,    // no --film: infinity focus where the lens has a real one (a diverging lens keeps a 1 mm film)
};

// The lens at the requested stop with the film at --film, else where a .zmx puts its image
// surface (file_film_distance_mm), else at infinity focus (at
// --wavelength; the lens keeps its dispersion, LensSystem::at_wavelength gives it at one
// wavelength). Throws
// InputError naming the option for a bad --film or --aperture (not positive, a stop larger
// than the lens allows), a bad iris option or mask, or, with Required, for a lens without a
// real infinity focus and no --film.
LensSystem open_lens_for_tool(const LensToolOptions& options, InfinityFocus infinity_focus);
// Its two steps: the prescription of options.lens (its warnings printed), and the lens made
// of a prescription with the options (the Python module's Lens.from_json has no file).
LensPrescription load_tool_prescription(const LensToolOptions& options);
LensSystem make_tool_lens(LensPrescription prescription, const LensToolOptions& options, InfinityFocus infinity_focus);

// check_rear_rim_clears_film (pupils) before a tool samples the rear plane: a rear surface
// reaching past the film names --film when it was given, else the lens file's rear surface
// (the film is where the file or the infinity focus put it).
void check_tool_film_clears_rear(const LensToolOptions& options, const LensSystem& lens);

// The keyword lines the lens reader skipped (LensPrescription::skipped), for --verbose.
void print_skipped_keywords(const LensPrescription& lens, std::ostream& out);

// Before any work: throws InputError naming `option` when `output` is the lens file LENS
// names or cannot be written (io/output_file.h check_output_writable).
void check_tool_output(const LensToolOptions& options, const std::string& output, const char* option);

// Writes a tool's output file through io/output_file.h, as the render writes its outputs: a
// new or regular file through a temporary renamed over it (no half-written file is left
// behind), a device, FIFO or symbolic link written through. Throws InputError naming
// `option` when it cannot be written (a full disk included).
void write_tool_output(const std::string& path, const std::string& text, const char* option);

}  // namespace lr
