// Where the shipped data (lenses/ and its glass catalogue) is found at run time.
#include "optics/shipped_data.h"

#include <cstdlib>
#include <filesystem>
#include <system_error>

namespace lr {
namespace {

namespace fs = std::filesystem;

bool path_is_directory(const fs::path& p) {
  std::error_code ec;
  return fs::is_directory(p, ec);
}

fs::path executable_directory() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : exe.parent_path();
}

}  // namespace

std::string shipped_lens_directory() {
  if (const char* env = std::getenv("LENSRENDER_LENS_DIR"); env != nullptr && *env != '\0') {
    if (path_is_directory(env)) return env;
  }
  const fs::path exe_dir = executable_directory();
  if (!exe_dir.empty()) {
    for (const char* up : {"../lenses", "../../lenses", "../../../lenses"}) {
      const fs::path candidate = (exe_dir / up).lexically_normal();
      if (path_is_directory(candidate)) return candidate.string();
    }
  }
#ifdef LR_SOURCE_LENS_DIR
  return LR_SOURCE_LENS_DIR;
#else
  return "lenses";
#endif
}

}  // namespace lr
