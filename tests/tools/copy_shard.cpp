// Benchmark helper (scripts/bench_distributed.py): writes shards 2..N of a render from the
// file of its shard 1, with shard 1's sums and the headers shards 2..N would have, so that a
// merge of N shards of a large image can be timed without rendering N shards. Through
// lensrender's own writer (partial_render_file.h), so the files are what a render writes,
// except that every shard holds the same samples' sums.
//   copy_shard BASE.shard-1-of-N.exr BASE
#include <cstdio>
#include <exception>

#include "app/partial_render_file.h"
#include "app/render_plan.h"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: copy_shard BASE.shard-1-of-N.exr BASE\n");
    return 2;
  }
  try {
    lr::PartialRender part = lr::read_partial_render(argv[1]);
    lr::Accumulator sums(part.width, part.height, lr::AovLayout(part.aovs).slots());
    lr::add_partial_render_sums(argv[1], sums, 0, part.height);
    for (int k = 2; k <= part.shards; ++k) {
      part.shard = k;
      part.range = lr::shard_range(k, part.shards, part.spp);
      for (uint32_t& n : part.tile_samples) n = part.range.count();
      lr::write_partial_render(lr::shard_path(argv[2], part.suffix, k, part.shards), part, sums);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "copy_shard: %s\n", e.what());
    return 1;
  }
  return 0;
}
