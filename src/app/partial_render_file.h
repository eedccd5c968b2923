// A partial render on disk (docs/distributed.md): a shard BASE.shard-K-of-N.exr, or a
// checkpoint BASE.checkpoint.exr. An OpenEXR file whose 16 UINT channels hold the exact
// fixed-point sums (accumulator.h) as 32-bit words, least significant first: R.w0..R.w3,
// G.*, B.*, W.* (the weights), then 4 words per AOV sum (render/aov.h), aov0.w0..aov0.w3,
// aov1.*, ..., in the AovLayout order of lensrender:part:aov (the --aov list). Its attributes:
//  - lensrender:run:* — the run's identity (run_identity.h), readable, and its hash;
//  - lensrender:part:* — this part: shard K of N, image I of a series, the sample range, which
//    samples each tile holds, the statistics counters, the contact-sheet label;
//  - every other lensrender:* — the final image's metadata, without its statistics.
#pragma once
#include <string>
#include <vector>

#include "app/run_identity.h"
#include "io/image_io.h"
#include "render/accumulator.h"
#include "render/renderer.h"

namespace lr {

struct PartialRender {
  RunIdentity identity;
  int shard = 1, shards = 1;  // K of N (1 of 1: a checkpoint of a whole render)
  int image = 0, images = 1;  // 0-based index in the series, series length
  std::string suffix;         // the image's file-name suffix in the series
  int width = 0, height = 0;
  int spp = 0;                // of the whole render
  AovSelection aovs;          // the AOVs whose sums follow the colour's
  SampleRange range;          // this part's samples
  std::vector<uint32_t> tile_samples;  // per tile: [range.begin, range.begin + n) are in the sums
  RenderStats stats;
  std::vector<std::string> label;  // under the image's thumbnail on a contact sheet
  int sheet_columns = 1;
  float exposure_scale = 1;
  ImageMetadata image_metadata;
  bool complete() const;
};

// The sample range of shard K of N (1-based K): [(K-1) spp / N, K spp / N).
SampleRange shard_range(int shard, int shards, int spp);

// Written to a temporary and renamed: a reader never sees half a file.
void write_partial_render(const std::string& path, const PartialRender& part, const Accumulator& sums);
// The header only. Throws InputError naming `path` for a file that is not a partial render.
PartialRender read_partial_render(const std::string& path);
// Adds rows [y_begin, y_end) of the file's sums to `sums` (of the file's size and AOV slots), reading them
// in strips. Calls for disjoint row ranges may run at once (each opens the file itself).
void add_partial_render_sums(const std::string& path, Accumulator& sums, int y_begin, int y_end);

}  // namespace lr
