// Fuzz target: a lens file as `lensrender lens info` and the renderer read it. The first
// byte picks the file name's extension, hence the format (.dat: pbrt, axpos, ISET tables;
// .zmx: Zemax; .json); the rest is the file: the parser (parse_lens_file_bytes, what
// load_lens_file does), the JSON writer (`lens convert`), LensSystem, paraxial and
// thick-lens analysis, focusing, an f-number, exit-pupil tables (fewer and coarser than the renderer's, so each input costs milliseconds; the same code)
// and a field survey. Bad input must end in InputError (exit 2); anything else escaping,
// an abort or a sanitizer report is a finding.
#include <cstdint>
#include <string_view>

#include "core/error.h"
#include "lens_files/lens_file.h"
#include "lens_files/lens_json.h"
#include "optics/lens_analysis.h"
#include "pupils/exit_pupil.h"

namespace {

void exercise(std::string_view bytes) {
  using namespace lr;
  if (bytes.empty()) return;
  static const char* names[] = {"fuzz.dat", "fuzz.zmx", "fuzz.json"};
  const std::string name = names[static_cast<unsigned char>(bytes[0]) % 3];
  const LensPrescription prescription = parse_lens_file_bytes(bytes.substr(1), name);
  // What loads must convert (`lens convert`): the JSON writer refuses invalid UTF-8 with an
  // exception that is not an InputError (issue 25).
  (void)write_lens_json(prescription);
  LensSystem lens(prescription, 1.0);
  const ParaxialProperties p = compute_paraxial_properties(lens);
  const double infinity_mm = infinity_focus_film_distance(lens);
  if (infinity_mm > 0) lens.set_film_distance_mm(infinity_mm);
  try {
    const double film_mm = film_distance_for_focus(lens, 10.0);
    (void)focus_distance_for_film(lens, film_mm);
  } catch (const InputError&) {
  }
  if (p.f_number > 0) {
    try {
      lens.set_stop_diameter_mm(stop_diameter_for_f_number(lens, 2 * p.f_number));
    } catch (const InputError&) {
    }
  }
  ExitPupilOptions options;
  options.radial_tables = 4;
  options.grid = 32;
  options.max_splits = 3;
  const ExitPupilSampler pupil(lens, 21.6, options);
  const double fields[] = {0.0, 1.0};
  (void)compute_field_survey(lens, pupil, fields, 256);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    exercise(std::string_view(reinterpret_cast<const char*>(data), size));
  } catch (const lr::InputError&) {
  }
  return 0;
}
