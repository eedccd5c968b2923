#include "app/partial_render_file.h"

#include <charconv>
#include <cstdio>
#include <sstream>

#include "core/error.h"
#include "io/exr_channels.h"
#include "io/image_io.h"

namespace lr {

namespace {

const std::string kRun = "lensrender:run:";
const std::string kPart = "lensrender:part:";

// The colour's 16 words, then 4 per AOV sum.
std::vector<std::string> channel_names(int aov_slots) {
  std::vector<std::string> n;
  for (const char* c : {"R", "G", "B", "W"})
    for (int w = 0; w < 4; ++w) n.push_back(std::string(c) + ".w" + std::to_string(w));
  for (int a = 0; a < aov_slots; ++a)
    for (int w = 0; w < 4; ++w) n.push_back("aov" + std::to_string(a) + ".w" + std::to_string(w));
  return n;
}
constexpr size_t kColourWords = 16;

// The FixedSums of pixel i in file order: R, G, B, W, then the AOV sums.
template <class Sums, class Visit>
void for_each_sum(Sums& sums, size_t i, Visit visit) {
  auto& p = sums.pixels()[i];
  for (auto* s : {&p.r, &p.g, &p.b, &p.weight}) visit(*s);
  for (auto& s : sums.aov_slots_of(i)) visit(s);
}

// Run-length list "count x value, ...": tiles of a pass finish in runs.
std::string encode_runs(const std::vector<uint32_t>& values) {
  std::string out;
  for (size_t i = 0; i < values.size();) {
    size_t j = i;
    while (j < values.size() && values[j] == values[i]) ++j;
    out += (out.empty() ? "" : ",") + std::to_string(j - i) + "x" + std::to_string(values[i]);
    i = j;
  }
  return out;
}

[[noreturn]] void damaged(const std::string& path, const std::string& what) {
  throw InputError(FileLoc{path}, "not a complete lensrender partial render: " + what);
}

uint64_t parse_count(const std::string& path, const std::string& what, const std::string& text) {
  uint64_t v = 0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || ec != std::errc() || ptr != text.data() + text.size()) damaged(path, "bad " + what + " '" + text + "'");
  return v;
}

std::vector<uint32_t> decode_runs(const std::string& path, const std::string& text) {
  std::vector<uint32_t> values;
  std::stringstream runs(text);
  for (std::string run; std::getline(runs, run, ',');) {
    const auto x = run.find('x');
    if (x == std::string::npos) damaged(path, "bad tile list");
    const uint64_t count = parse_count(path, "tile count", run.substr(0, x));
    const uint64_t value = parse_count(path, "tile samples", run.substr(x + 1));
    if (count > (uint64_t(1) << 26) || values.size() + count > (uint64_t(1) << 26)) damaged(path, "too many tiles");
    values.insert(values.end(), size_t(count), uint32_t(value));
  }
  return values;
}

std::string encode_counters(const RenderStats& s) {
  std::string out = std::to_string(s.camera_samples) + " " + std::to_string(s.camera_rays_passed) + " " +
                    std::to_string(s.scene_rays) + " " + std::to_string(s.nonfinite_samples) + " " +
                    std::to_string(s.out_of_range_samples);
  for (int b = 0; b < kSurvivalBins; ++b)
    out += " " + std::to_string(s.samples_by_radius[size_t(b)]) + " " + std::to_string(s.passed_by_radius[size_t(b)]);
  return out;
}

RenderStats decode_counters(const std::string& path, const std::string& text) {
  std::vector<uint64_t> v;
  std::stringstream in(text);
  for (std::string word; in >> word;) v.push_back(parse_count(path, "counter", word));
  if (v.size() != 5 + 2 * size_t(kSurvivalBins)) damaged(path, "bad counters");
  RenderStats s;
  s.camera_samples = v[0];
  s.camera_rays_passed = v[1];
  s.scene_rays = v[2];
  s.nonfinite_samples = v[3];
  s.out_of_range_samples = v[4];
  for (size_t b = 0; b < size_t(kSurvivalBins); ++b) {
    s.samples_by_radius[b] = v[5 + 2 * b];
    s.passed_by_radius[b] = v[6 + 2 * b];
  }
  return s;
}

ImageMetadata part_metadata(const PartialRender& p) {
  ImageMetadata md = p.image_metadata;
  for (const auto& [key, value] : p.identity.fields) md.strings.emplace_back(kRun + key, value);
  md.strings.emplace_back(kRun + "hash", p.identity.hash);
  std::string label;
  for (const auto& line : p.label) label += (label.empty() ? "" : "\n") + line;
  md.strings.insert(md.strings.end(), {{kPart + "suffix", p.suffix},
                                       {kPart + "aov", p.aovs.list()},
                                       {kPart + "tile_samples", encode_runs(p.tile_samples)},
                                       {kPart + "counters", encode_counters(p.stats)},
                                       {kPart + "label", label}});
  md.floats.insert(md.floats.end(), {{kPart + "render_s", float(p.stats.render_s)}, {kPart + "exposure_scale", p.exposure_scale}});
  md.ints.insert(md.ints.end(), {{kPart + "shard", p.shard},
                                 {kPart + "shards", p.shards},
                                 {kPart + "image", p.image},
                                 {kPart + "images", p.images},
                                 {kPart + "spp", p.spp},
                                 {kPart + "sample_begin", int(p.range.begin)},
                                 {kPart + "sample_end", int(p.range.end)},
                                 {kPart + "sheet_columns", p.sheet_columns}});
  return md;
}

}  // namespace

bool PartialRender::complete() const {
  for (const uint32_t n : tile_samples)
    if (n != range.count()) return false;
  return !tile_samples.empty();
}

SampleRange shard_range(int shard, int shards, int spp) {
  LR_CHECK(1 <= shard && shard <= shards && shards <= spp);
  return {uint32_t(uint64_t(shard - 1) * uint64_t(spp) / uint64_t(shards)), uint32_t(uint64_t(shard) * uint64_t(spp) / uint64_t(shards))};
}

void write_partial_render(const std::string& path, const PartialRender& part, const Accumulator& sums) {
  LR_CHECK(sums.width() == part.width && sums.height() == part.height && sums.aov_slots() == AovLayout(part.aovs).slots());
  write_uint_exr(path, part.width, part.height, channel_names(sums.aov_slots()), part_metadata(part),
                 [&](int y0, int y1, std::span<uint32_t> out) {
                   size_t o = 0;
                   for (size_t i = size_t(y0) * size_t(part.width); i < size_t(y1) * size_t(part.width); ++i)
                     for_each_sum(sums, i, [&](const FixedSum& s) {
                       const uint64_t low = s.low_word(), high = uint64_t(s.high_word());
                       for (const uint64_t word : {low, high}) {
                         out[o++] = uint32_t(word);
                         out[o++] = uint32_t(word >> 32);
                       }
                     });
                 });
}

PartialRender read_partial_render(const std::string& path) {
  // OpenImageIO would say "could not find a format reader" for a folder.
  if (const std::string problem = input_file_problem(path); !problem.empty()) throw InputError(FileLoc{path}, problem);
  const ImageMetadata md = read_image_metadata(path, "lensrender:");
  // The AOV list first: it says which channels the file must have.
  std::string aov_list;
  for (const auto& [k, v] : md.strings)
    if (k == kPart + "aov") aov_list = v;
  AovSelection aovs;
  try {
    aovs = parse_aov_selection(aov_list, "render");
  } catch (const InputError&) {
    damaged(path, "bad AOV list '" + aov_list + "'");
  }
  const UintExrReader reader(path, channel_names(AovLayout(aovs).slots()));
  PartialRender p;
  p.aovs = aovs;
  p.width = reader.width();
  p.height = reader.height();
  // OpenEXR drops empty strings: `optional` ones read back as "".
  auto str = [&](const std::string& key, bool optional = false) -> std::string {
    for (const auto& [k, v] : md.strings)
      if (k == key) return v;
    if (optional) return "";
    damaged(path, "no " + key);
  };
  auto num = [&](const std::string& key) -> int {
    for (const auto& [k, v] : md.ints)
      if (k == key) return v;
    damaged(path, "no " + key);
  };
  std::vector<std::pair<std::string, std::string>> run;
  for (const auto& [k, v] : md.strings)
    if (k.rfind(kRun, 0) == 0 && k != kRun + "hash") run.emplace_back(k.substr(kRun.size()), v);
  p.identity = make_run_identity(std::move(run));
  if (p.identity.hash != str(kRun + "hash")) damaged(path, "its run identity does not match its hash");
  p.shard = num(kPart + "shard");
  p.shards = num(kPart + "shards");
  p.image = num(kPart + "image");
  p.images = num(kPart + "images");
  p.spp = num(kPart + "spp");
  p.range = {uint32_t(num(kPart + "sample_begin")), uint32_t(num(kPart + "sample_end"))};
  p.sheet_columns = num(kPart + "sheet_columns");
  if (!(1 <= p.shard && p.shard <= p.shards && 0 <= p.image && p.image < p.images && p.range.begin < p.range.end &&
        p.range.end <= uint32_t(p.spp)))
    damaged(path, "inconsistent shard, image or sample range");
  p.suffix = str(kPart + "suffix", true);
  p.tile_samples = decode_runs(path, str(kPart + "tile_samples"));
  if (p.tile_samples.size() != size_t(tile_count(p.width, p.height))) damaged(path, "wrong number of tiles");
  for (const uint32_t n : p.tile_samples)
    if (n > p.range.count()) damaged(path, "a tile holds more samples than its range");
  p.stats = decode_counters(path, str(kPart + "counters"));
  std::stringstream label(str(kPart + "label"));
  for (std::string line; std::getline(label, line);) p.label.push_back(line);
  for (const auto& [k, v] : md.floats) {
    if (k == kPart + "render_s") p.stats.render_s = v;
    else if (k == kPart + "exposure_scale") p.exposure_scale = v;
  }
  auto is_image_key = [&](const std::string& k) { return k.rfind(kRun, 0) != 0 && k.rfind(kPart, 0) != 0; };
  for (const auto& e : md.strings)
    if (is_image_key(e.first)) p.image_metadata.strings.push_back(e);
  for (const auto& e : md.floats)
    if (is_image_key(e.first)) p.image_metadata.floats.push_back(e);
  for (const auto& e : md.ints)
    if (is_image_key(e.first)) p.image_metadata.ints.push_back(e);
  return p;
}

void add_partial_render_sums(const std::string& path, Accumulator& sums, int y_begin, int y_end) {
  UintExrReader reader(path, channel_names(sums.aov_slots()));
  LR_CHECK(reader.width() == sums.width() && reader.height() == sums.height());
  LR_CHECK(0 <= y_begin && y_begin <= y_end && y_end <= sums.height());
  const size_t w = size_t(sums.width()), words = kColourWords + 4 * size_t(sums.aov_slots());
  std::vector<uint32_t> strip(size_t(kExrStripRows) * w * words);
  for (int y0 = y_begin; y0 < y_end; y0 += kExrStripRows) {
    const int y1 = std::min(y_end, y0 + kExrStripRows);
    const std::span<uint32_t> rows(strip.data(), size_t(y1 - y0) * w * words);
    reader.read_rows(y0, y1, rows);
    size_t o = 0;
    for (size_t i = size_t(y0) * w; i < size_t(y1) * w; ++i)
      for_each_sum(sums, i, [&](FixedSum& s) {
        const uint64_t low = uint64_t(rows[o]) | (uint64_t(rows[o + 1]) << 32);
        const uint64_t high = uint64_t(rows[o + 2]) | (uint64_t(rows[o + 3]) << 32);
        s += FixedSum::from_words(low, int64_t(high));
        o += 4;
      });
  }
}

}  // namespace lr
