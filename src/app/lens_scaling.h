// --lens-scale and --efl: a prescription scaled to another focal length. Patent lenses are
// often normalised to an EFL of 1 mm or 100 mm; scaling every length of a lens by F scales
// its EFL, BFD and pupils by F and keeps its f-number and field of view.
#pragma once
#include "optics/prescription.h"

namespace lr {

// Every length of the prescription times `factor` (> 0): radii, thicknesses, apertures,
// ISET's nominal focal length, and each asphere coefficient A_2i as the sag
// z'(r) = F z(r / F) requires (A_2i F^(1 - 2i)); conic constants and glasses stay.
LensPrescription scale_prescription(LensPrescription prescription, double factor);

// The factor that gives the prescription a paraxial EFL of efl_mm (> 0); InputError for
// --efl when the lens has no positive focal length.
double scale_for_efl(const LensPrescription& prescription, double efl_mm);

}  // namespace lr
