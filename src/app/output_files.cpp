#include "app/output_files.h"

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>

#include "core/error.h"
#include "io/image_io.h"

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
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw InputError::for_option(option, "'" + path + "' is a directory");
  fs::path dir = fs::absolute(path).parent_path();
  while (!dir.empty() && !fs::exists(dir, ec)) dir = dir.parent_path();
  if (dir.empty() || !fs::is_directory(dir, ec))
    throw InputError::for_option(option, "cannot create '" + path + "': '" + dir.string() + "' is not a directory");
  if (::access(dir.c_str(), W_OK) != 0)
    throw InputError::for_option(option, "cannot write '" + path + "': '" + dir.string() + "' is not writable");
}

void write_text_atomically(const std::string& path, const std::string& text) {
  const std::string tmp = temporary_path_for(path);
  {
    std::ofstream file(tmp, std::ios::binary);
    file << text;
    file.close();
    if (!file) throw InputError(FileLoc{path}, "cannot write file");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw InputError(FileLoc{path}, "cannot write file: " + ec.message());
  }
}

WrittenFiles::~WrittenFiles() {
  if (m_committed) return;
  for (const auto& path : m_paths) {
    std::error_code ec;
    fs::remove(path, ec);
  }
}

}  // namespace lr
