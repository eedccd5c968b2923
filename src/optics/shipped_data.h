// Where the data shipped with lensrender (lenses/, with the glass catalogue in lenses/glass/)
// is found at run time.
#pragma once
#include <string>

namespace lr {

// Folder of the shipped lenses: LENSRENDER_LENS_DIR, next to the executable, or the source tree.
std::string shipped_lens_directory();

}  // namespace lr
