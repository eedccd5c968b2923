// Lens files: picks the reader for a file, finds shipped lenses by name.
#include "lens_files/lens_file.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>

#include "core/error.h"
#include "lens_files/lens_json.h"
#include "lens_files/table_file.h"
#include "lens_files/zemax_file.h"
#include "optics/glass.h"
#include "optics/shipped_data.h"

namespace lr {
namespace {

// A .zmx GLAS name through the shipped glass catalogue (glass.h): the file's GCAT makers
// first, then the others (GCAT also names catalogues that are not shipped, e.g. MISC).
GlassIndex lookup_catalogue_glass(std::string_view name, std::span<const std::string> gcat, const FileLoc& where) {
  const GlassCatalogue& catalogue = shipped_glass_catalogue();
  std::vector<std::string> order;
  for (const std::string& maker : gcat)
    for (const std::string& known : catalogue.makers())
      if (std::equal(maker.begin(), maker.end(), known.begin(), known.end(),
                     [](char x, char y) { return std::toupper((unsigned char)x) == std::toupper((unsigned char)y); }) &&
          std::find(order.begin(), order.end(), known) == order.end())
        order.push_back(known);
  for (const std::string& known : catalogue.makers())
    if (std::find(order.begin(), order.end(), known) == order.end()) order.push_back(known);
  const CatalogueGlass& glass = catalogue.lookup(name, order, where);
  return {catalogue_glass_index(glass, kWavelengthD_nm), Medium::from_glass(glass, where).abbe_number(), glass};
}

bool has_extension(const std::string& path, std::string_view extension) {
  std::string e = std::filesystem::path(path).extension().string();
  for (char& c : e) c = char(std::tolower((unsigned char)c));
  return e == extension;
}

}  // namespace

LensPrescription load_lens_file(const std::string& path, LensFileFormat format) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError({path, 0, 0}, "cannot open the lens file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw InputError({path, 0, 0}, "cannot read the lens file");
  return parse_lens_file_bytes(text.str(), path, format);
}

LensPrescription parse_lens_file_bytes(std::string_view bytes, const std::string& path, LensFileFormat format) {
  if (format == LensFileFormat::Auto && has_extension(path, ".zmx")) format = LensFileFormat::Zemax;
  if (format == LensFileFormat::Auto && has_extension(path, ".json")) format = LensFileFormat::Json;
  LensPrescription lens;
  if (format == LensFileFormat::Zemax) {
    lens = parse_zemax_text(decode_lens_file_text(bytes), path, lookup_catalogue_glass);
  } else if (format == LensFileFormat::Json || format == LensFileFormat::IsetJson) {
    lens = parse_lens_json(bytes, path);
  } else {
    return parse_lens_text(bytes, path, format);
  }
  lens.name = std::filesystem::path(path).stem().string();
  return lens;
}

namespace fs = std::filesystem;

namespace {

bool path_is_file(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}

}  // namespace

std::string resolve_lens_path(const std::string& name_or_path) {
  if (name_or_path.empty()) throw InputError::for_option("--lens", "empty lens name");
  if (path_is_file(name_or_path)) return name_or_path;
  const fs::path dir = shipped_lens_directory();
  const std::vector<std::string> names = {name_or_path, name_or_path + ".dat", name_or_path + ".zmx",
                                          name_or_path + ".json"};
  // The top level first (lenses/dgauss.dat is the 50 mm lens), then the subfolders in
  // name order (kolb/, iset/ ...), so the answer never depends on directory order.
  for (const std::string& n : names) {
    if (path_is_file(dir / n)) return (dir / n).string();
  }
  std::vector<fs::path> subdirs;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->is_directory(ec)) subdirs.push_back(it->path());
  }
  std::sort(subdirs.begin(), subdirs.end());
  for (const fs::path& sub : subdirs) {
    for (const std::string& n : names) {
      if (path_is_file(sub / n)) return (sub / n).string();
    }
  }
  throw InputError::for_option("--lens", "no lens file " + quote_input(name_or_path, 200) + " and no shipped lens of that name in " +
                                             dir.string() + " (`lensrender lens list` shows them)");
}

LensFileFormat lens_file_format_from_name(std::string_view name) {
  if (name == "pbrt") return LensFileFormat::Pbrt;
  if (name == "axpos") return LensFileFormat::Axpos;
  if (name == "iset") return LensFileFormat::Iset;
  if (name == "zemax") return LensFileFormat::Zemax;
  if (name == "json") return LensFileFormat::Json;
  return LensFileFormat::Auto;
}

std::optional<double> file_film_distance_mm(const LensPrescription& lens) {
  if (lens.format != LensFileFormat::Zemax || lens.surfaces.empty() || !(lens.surfaces.back().thickness_mm > 0))
    return std::nullopt;
  return lens.surfaces.back().thickness_mm;
}

const char* lens_file_format_name(LensFileFormat format) {
  switch (format) {
    case LensFileFormat::Auto: return "auto";
    case LensFileFormat::Pbrt: return "pbrt";
    case LensFileFormat::Axpos: return "axpos";
    case LensFileFormat::Iset: return "iset";
    case LensFileFormat::Zemax: return "zemax";
    case LensFileFormat::Json: return "json";
    case LensFileFormat::IsetJson: return "iset-json";
  }
  return "unknown";
}

}  // namespace lr
