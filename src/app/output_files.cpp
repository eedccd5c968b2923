#include "app/output_files.h"

#include <algorithm>
#include <filesystem>
#include <set>

#include "core/error.h"
#include "io/image_io.h"
#include "io/output_file.h"

namespace lr {
namespace fs = std::filesystem;

namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}

// Equal paths after resolving ".", ".." and symbolic links of the existing part.
std::string canonical_key(const std::string& path) {
  std::error_code ec;
  const fs::path p = fs::weakly_canonical(fs::absolute(path), ec);
  return ec ? fs::absolute(path).lexically_normal().string() : p.string();
}

}  // namespace

bool has_image_extension(const std::string& path) {
  static const std::set<std::string> extensions = {".exr", ".png", ".tif", ".tiff", ".hdr", ".jpg", ".jpeg",
                                                   ".pfm", ".bmp", ".tga", ".ppm", ".webp"};
  return extensions.count(lower(fs::path(path).extension().string())) > 0;
}

std::string output_base(const std::string& output) {
  if (!has_image_extension(output)) return output;
  return output.substr(0, output.size() - fs::path(output).extension().string().size());
}

std::vector<std::string> output_paths_for(const std::string& output, const std::string& suffix) {
  if (has_image_extension(output)) return {output_base(output) + suffix + fs::path(output).extension().string()};
  return {output + suffix + ".exr", output + suffix + ".png"};
}

void check_outputs_against(const std::vector<OutputEntry>& outputs, const std::vector<std::string>& inputs) {
  std::set<std::string> input_keys;
  for (const auto& in : inputs) input_keys.insert(canonical_key(in));
  std::set<std::string> seen;
  for (const auto& out : outputs) {
    const std::string key = canonical_key(out.path);
    if (input_keys.count(key)) throw InputError::for_option(out.option, "'" + out.path + "' is an input of this run; refusing to overwrite it");
    if (!seen.insert(key).second) throw InputError::for_option(out.option, "'" + out.path + "' would be written twice");
  }
}

void check_writable(const std::string& option, const std::string& path) {
  try {
    // An existing device or FIFO without an image extension cannot be an image's base name.
    if (option == "--output" && classify_output(path) == OutputKind::WriteThrough && !has_image_extension(path))
      throw InputError(FileLoc{path}, "is not a regular file; -o takes a file name (with an image extension to "
                                      "write one file through it) or a base name");
    check_output_writable(path);
  } catch (const InputError& e) {
    throw InputError::for_option(option, e.what());
  }
}

void write_text_atomically(const std::string& path, const std::string& text) { write_output_file(path, text); }

void rethrow_listing_written(const WrittenFiles& written) {
  const std::vector<std::string>& paths = written.paths();
  if (paths.empty()) throw;
  // A series writes up to 10,000 images: the first few name the place, the count the rest.
  constexpr size_t kNamed = 6;
  std::string note = "; kept what was written before: ";
  for (size_t i = 0; i < paths.size() && i < kNamed; ++i) note += (i ? ", " : "") + paths[i];
  if (paths.size() > kNamed) note += " and " + std::to_string(paths.size() - kNamed) + " more files";
  try {
    throw;
  } catch (const InputError& e) {
    throw InputError(e.location(), e.message() + note);
  } catch (const std::exception& e) {
    throw std::runtime_error(e.what() + note);
  }
}

}  // namespace lr
