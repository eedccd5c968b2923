// --aperture-mask: a built-in transmission mask (star, pentagon, square, gaussian) or a grey
// image read with OpenImageIO (optics/iris.h maps it onto the stop).
#pragma once
#include <memory>
#include <string>

#include "app/cli_fwd.h"

#include "optics/iris.h"

namespace lr {

// The check of every --aperture-mask option: refuses an empty value.
CLI::Validator aperture_mask_value();

// The built-in names are reserved (a file called "star" is given as ./star). A file's
// pixels are transmissions as stored (8- and 16-bit formats scaled to [0, 1], no sRGB
// decoding: a grey of 128 transmits 128/255): one channel as is, two (grey and alpha) the
// first, three or more the Rec. 709 luminance of the first three. Throws
// InputError::for_option("--aperture-mask", ...) for a missing file, one that is not a
// regular file, an unreadable one, a value outside [0, 1] and a mask that passes no light.
std::shared_ptr<const TransmissionMask> load_aperture_mask(const std::string& spec);

}  // namespace lr
