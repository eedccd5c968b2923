// Reader for sequential Zemax lens files (.zmx), lenses/FORMAT.md "Zemax .zmx".
//
// A .zmx file lists surfaces from the object (SURF 0) to the image (the last SURF), each
// followed by indented properties (CURV curvature, DISZ thickness after it, GLAS medium after
// it, DIAM semi-diameter, CONI, PARM, STOP). Zemax's axis runs from object to image with a
// radius > 0 when the centre of curvature lies toward the image: the same order and signs as
// a pbrt table read front (scene) to back (film), so the lens rows are SURF 1 .. N-1 in file
// order, and the object and image surfaces are not rows. The thickness after the last lens
// surface (its DISZ, the distance to the image surface) is kept as the prescription's image
// distance, as in ISET files.
#pragma once
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "core/error.h"
#include "optics/prescription.h"

namespace lr {

// A glass's d-line index and Abbe number, and for a catalogue glass the glass itself (its
// formula gives the spectral camera n(lambda)).
struct GlassIndex {
  double nd = 1;
  std::optional<double> vd;
  std::optional<CatalogueGlass> glass;
};

// Looks up a catalogue glass by name, with the file's GCAT makers in order (may be empty);
// throws InputError at `where` when it does not know the glass.
using GlassLookup = std::function<GlassIndex(std::string_view name, std::span<const std::string> makers,
                                             const FileLoc& where)>;

// Decodes the bytes of a lens file to UTF-8 text: UTF-16 LE with a byte-order mark (how
// Zemax saves), UTF-8 with or without one, and anything else as ISO-8859-1 (Zemax's older
// "ANSI" files). A lone UTF-16 surrogate becomes U+FFFD. Line endings are kept.
std::string decode_lens_file_text(std::string_view bytes);

// Parses .zmx text (already decoded). Throws InputError("path:line: ...") for everything the
// renderer cannot represent (mirrors, coordinate breaks and other surface types, annular or
// non-circular apertures, non-sequential or multi-configuration data) and for malformed
// values. Keywords that do not change the optics are skipped and listed in
// LensPrescription::skipped; an unknown keyword inside a SURF block stays in that surface
// and is listed in LensPrescription::warnings.
LensPrescription parse_zemax_text(std::string_view text, const std::string& path, const GlassLookup& lookup_glass);

}  // namespace lr
