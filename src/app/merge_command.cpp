#include "app/merge_command.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>

#include <tbb/parallel_for.h>

#include <CLI/CLI.hpp>

#include "app/image_writer.h"
#include "app/option_values.h"
#include "app/output_files.h"
#include "app/partial_render_file.h"
#include "core/error.h"
#include "core/progress.h"
#include "io/exr_channels.h"

namespace lr {
namespace fs = std::filesystem;

namespace {

struct Part {
  std::string path;
  PartialRender header;
};

std::string range_text(uint32_t a, uint32_t b) { return "[" + std::to_string(a) + ", " + std::to_string(b) + ")"; }

// "shards 3, 5 of 8 ('out/x.shard-3-of-8.exr', ...)" for the shards of N whose samples lie in
// [a, b), named after a present shard's file; "" when no whole shard of N does.
std::string missing_shards(uint32_t a, uint32_t b, const Part& present) {
  const PartialRender& h = present.header;
  std::string ks, files;
  const std::string name = present.path;
  const std::string tag = "shard-" + std::to_string(h.shard) + "-of-" + std::to_string(h.shards);
  const size_t at = name.rfind(tag);
  for (int k = 1; k <= h.shards; ++k) {
    const SampleRange r = shard_range(k, h.shards, h.spp);
    if (r.begin < a || r.end > b) continue;
    ks += (ks.empty() ? "" : ", ") + std::to_string(k);
    if (at != std::string::npos)
      files += (files.empty() ? "'" : ", '") +
               name.substr(0, at) + "shard-" + std::to_string(k) + "-of-" + std::to_string(h.shards) +
               name.substr(at + tag.size()) + "'";
  }
  if (ks.empty()) return "";
  return ": shard" + std::string(ks.find(',') == std::string::npos ? " " : "s ") + ks + " of " +
         std::to_string(h.shards) + (files.empty() ? "" : " (" + files + ")");
}

std::string image_name(const PartialRender& p) {
  return "image " + std::to_string(p.image + 1) + " of " + std::to_string(p.images) +
         (p.suffix.empty() ? "" : " (" + p.suffix.substr(p.suffix.front() == '_' ? 1 : 0) + ")");
}

// Every shard must come from the run of the first one.
void check_same_run(const std::vector<Part>& parts) {
  const Part& first = parts.front();
  for (const Part& p : parts) {
    if (const auto difference = describe_difference(first.header.identity, first.path, p.header.identity, p.path))
      throw InputError(FileLoc{p.path}, "is a shard of another run than '" + first.path + "': " + *difference + " differs");
    if (p.header.images != first.header.images || p.header.width != first.header.width)
      throw InputError(FileLoc{p.path}, "is a shard of another series than '" + first.path + "'");
  }
}

// Problems with the sample ranges of one image's shards, sorted by range: incomplete shards
// (checkpoints), samples held twice, samples missing.
void check_coverage(std::vector<const Part*>& parts, const PartialRender& any, std::vector<std::string>& problems) {
  const std::string image = image_name(any);
  if (parts.empty()) {
    problems.push_back(image + ": no shard");
    return;
  }
  std::sort(parts.begin(), parts.end(), [](const Part* a, const Part* b) {
    return std::pair(a->header.range.begin, a->header.range.end) < std::pair(b->header.range.begin, b->header.range.end);
  });
  uint32_t covered = 0;
  const Part* previous = nullptr;
  for (const Part* p : parts) {
    const PartialRender& h = p->header;
    if (!h.complete())
      problems.push_back("'" + p->path + "': shard " + std::to_string(h.shard) + " of " + std::to_string(h.shards) +
                         " is incomplete (a checkpoint: " + std::to_string(*std::min_element(h.tile_samples.begin(), h.tile_samples.end())) +
                         " of its " + std::to_string(h.range.count()) + " samples in some tiles); finish it with --resume");
    if (h.range.begin < covered)
      problems.push_back(image + ": samples " + range_text(h.range.begin, std::min(covered, h.range.end)) + " are in both '" +
                         previous->path + "' and '" + p->path + "' (duplicate)");
    else if (h.range.begin > covered)
      problems.push_back(image + ": samples " + range_text(covered, h.range.begin) + " of " + std::to_string(h.spp) +
                         " are missing" + missing_shards(covered, h.range.begin, *p));
    if (h.range.end > covered) {
      covered = h.range.end;
      previous = p;
    }
  }
  if (covered < uint32_t(any.spp))
    problems.push_back(image + ": samples " + range_text(covered, uint32_t(any.spp)) + " of " + std::to_string(any.spp) +
                       " are missing" + missing_shards(covered, uint32_t(any.spp), *parts.back()));
}

// The images in series order, each with its shards; throws InputError listing every problem.
std::vector<std::vector<const Part*>> group_and_check(const std::vector<Part>& parts) {
  check_same_run(parts);
  const int images = parts.front().header.images;
  std::vector<std::vector<const Part*>> by_image(static_cast<size_t>(images));
  std::vector<const PartialRender*> example(size_t(images), &parts.front().header);
  for (const Part& p : parts) {
    by_image[size_t(p.header.image)].push_back(&p);
    example[size_t(p.header.image)] = &p.header;
  }
  std::vector<std::string> problems;
  for (int i = 0; i < images; ++i) {
    PartialRender any = *example[size_t(i)];
    if (any.image != i) {  // an image without shards: name it by its index only
      any.image = i;
      any.suffix.clear();
    }
    check_coverage(by_image[size_t(i)], any, problems);
  }
  if (!problems.empty()) {
    std::string message = "cannot merge, nothing written:";
    for (const auto& p : problems) message += "\n  " + p;
    throw InputError::for_option("merge", message);
  }
  return by_image;
}

struct MergedImage {
  ImageRgb pixels;
  AovImage aovs;
  RenderStats stats;
};

MergedImage merge_image(const std::vector<const Part*>& parts) {
  const PartialRender& first = parts.front()->header;
  const AovLayout aovs(first.aovs);
  Accumulator sums(first.width, first.height, aovs.slots());
  MergedImage merged;
  for (const Part* p : parts) merged.stats += p->header.stats;
  // Bands of rows in parallel, each reading its rows of every shard: decoding the shards'
  // compressed sums is the merge's cost (64 4K shards: 34 GB of sums), and the sums are
  // exact fixed point, so the order of the additions cannot change the image.
  const int band_rows = 4 * kExrStripRows;
  const int bands = (first.height + band_rows - 1) / band_rows;
  tbb::parallel_for(0, bands, [&](int band) {
    const int y0 = band * band_rows, y1 = std::min(first.height, y0 + band_rows);
    for (const Part* p : parts) add_partial_render_sums(p->path, sums, y0, y1);
  });
  merged.pixels = sums.develop();
  merged.aovs = develop_aovs(sums, aovs);
  return merged;
}

// The names of the ids (render --aov id) the shards carry; "" without.
std::string id_names_of(const PartialRender& p) {
  for (const auto& [k, v] : p.image_metadata.strings)
    if (k == "lensrender:id_names") return v;
  return "";
}
std::string ids_path_for(const MergeOptions& o) { return output_base(o.output) + ".ids.json"; }

std::vector<OutputEntry> planned_outputs(const MergeOptions& o, const std::vector<std::vector<const Part*>>& images) {
  std::vector<OutputEntry> outputs;
  if (!id_names_of(images.front().front()->header).empty()) outputs.push_back({"--output", ids_path_for(o)});
  for (const auto& parts : images)
    for (const auto& path : output_paths_for(o.output, parts.front()->header.suffix)) outputs.push_back({"--output", path});
  if (images.size() > 1 && o.contact_sheet) outputs.push_back({"--output", output_base(o.output) + "_sheet.png"});
  return outputs;
}

}  // namespace

void run_merge_command(const MergeOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  if (o.shards.empty()) throw InputError::for_option("merge", "no shard files given");
  if (o.output.empty()) throw InputError::for_option("--output", "required (the base name of the merged images)");
  std::vector<Part> parts;
  for (const auto& path : o.shards) parts.push_back({path, read_partial_render(path)});
  const auto images = group_and_check(parts);
  const std::vector<OutputEntry> outputs = planned_outputs(o, images);
  check_outputs_against(outputs, o.shards);
  for (const auto& out : outputs) check_writable(out.option, out.path);

  WrittenFiles written;
  try {
    std::vector<ImageRgb> thumbnails;
    std::vector<std::vector<std::string>> labels;
    ProgressBar progress("merge", parts.size(), o.quiet);
    for (const auto& image_parts : images) {
      const PartialRender& h = image_parts.front()->header;
      const MergedImage merged = merge_image(image_parts);
      ImageMetadata md = h.image_metadata;
      add_render_metadata(md, merged.stats, uint32_t(h.spp), uint32_t(h.spp), false);
      for (const auto& path : output_paths_for(o.output, h.suffix)) {
        fs::create_directories(fs::absolute(path).parent_path());
        write_rendered_image(path, merged.pixels, merged.aovs, h.exposure_scale, md);
        written.add(path);
      }
      thumbnails.push_back(make_thumbnail(merged.pixels, kThumbnailWidthPx));
      labels.push_back(h.label);
      progress.advance(image_parts.size());
    }
    progress.finish();
    if (const std::string names = id_names_of(parts.front().header); !names.empty()) {
      write_text_atomically(ids_path_for(o), names);
      written.add(ids_path_for(o));
    }
    if (images.size() > 1 && o.contact_sheet) {
      const PartialRender& h = parts.front().header;
      const std::string sheet = output_base(o.output) + "_sheet.png";
      write_contact_sheet_file(sheet, thumbnails, labels, h.sheet_columns, h.exposure_scale);
      written.add(sheet);
    }
  } catch (...) {
    rethrow_listing_written(written);  // the merged images stay (issue 25)
  }
  if (!o.quiet) {
    const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const auto& files = written.paths();
    const std::string listed = files.size() > 3 ? std::to_string(files.size()) + " files (" + output_base(o.output) + "_*)"
                                                : [&] {
                                                    std::string s;
                                                    for (const auto& f : files) s += (s.empty() ? "" : ", ") + f;
                                                    return s;
                                                  }();
    std::printf("lensrender merge: %zu shards of %zu image%s in %s; wrote %s\n", parts.size(), images.size(),
                images.size() == 1 ? "" : "s", format_duration(wall_s).c_str(), printable_inline(listed).c_str());
    std::fflush(stdout);
  }
}

void add_merge_command(CLI::App& app) {
  auto options = std::make_shared<MergeOptions>();
  CLI::App* merge = app.add_subcommand(
      "merge", "Merge the shards of a render (--shard K/N) into the final images, bit for bit a single run's");
  merge->add_option("shards", options->shards, "Shard files BASE.shard-K-of-N.exr (every image of a series)")->required();
  merge->add_option("-o,--output", options->output,
                    "Output base (BASE.exr + BASE.png per image, as the render command names them) or a path "
                    "with an image extension")
      ->required();
  merge->add_flag("!--no-contact-sheet", options->contact_sheet, "Do not write BASE_sheet.png for a series");
  merge->add_flag("-q,--quiet", options->quiet, "No progress bar and no summary line");
  merge->callback([options] { run_merge_command(*options); });
}

}  // namespace lr
