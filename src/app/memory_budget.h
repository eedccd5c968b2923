// The render's memory, estimated before it starts, against the limits the process runs
// under (issue 27): `--resolution 12000x12000` under a 6 GB limit, as Slurm's --mem sets,
// died of std::bad_alloc once the film was allocated (exit 1, nothing said about why).
//
// Two limits apply: the address-space limit (RLIMIT_AS, `ulimit -v`), which counts the
// process's virtual size, and the cgroup's memory limit (v2 memory.max, v1
// memory.limit_in_bytes, the tightest on the way up the hierarchy), which counts resident
// memory. Each is compared with what the process already uses by its own count (the loaded
// scene and its BVH once loaded, libraries, threads) plus what the render will allocate.
#pragma once
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace lr {

struct RenderPlan;

// What an image's render allocates beyond what is in use when it starts, at its peak (the
// images of a series are rendered one after the other).
struct RenderMemoryEstimate {
  uint64_t film_sums_bytes = 0;     // the film's exact fixed-point sums (accumulator.h)
  uint64_t image_bytes = 0;         // the developed image and the writer's copies of it
  uint64_t pupil_tables_bytes = 0;  // exit-pupil tables, built with the image's camera
  uint64_t total() const { return film_sums_bytes + image_bytes + pupil_tables_bytes; }
};
// aov_slots, aov_channels: of the AovLayout (render/aov.h), 0 without AOVs.
RenderMemoryEstimate estimate_render_memory(int width_px, int height_px, int aov_slots = 0, int aov_channels = 0);

struct MemoryLimit {
  uint64_t bytes = 0;
  bool counts_address_space = false;  // RLIMIT_AS: the virtual size; a cgroup: resident memory
  std::string name;                   // for messages: "the address-space limit (ulimit -v)"
};

// "max" (v2) and v1's "no limit" (a page-rounded 2^63 - 1) give nullopt, as does text that
// is not a number.
std::optional<uint64_t> parse_cgroup_memory_limit(const std::string& text);
// The tightest cgroup memory limit of the process described by `proc_self_cgroup` (the text
// of /proc/self/cgroup), looked up under `cgroup_root` (/sys/fs/cgroup): its own cgroup and
// each ancestor, then the root's files (a container sees its own cgroup as the root).
std::optional<MemoryLimit> find_cgroup_memory_limit(const std::string& proc_self_cgroup,
                                                    const std::string& cgroup_root);
// RLIMIT_AS and this process's cgroup limit, those that are set.
std::vector<MemoryLimit> current_memory_limits();

// Throws InputError naming --resolution when the estimate and what is in use exceed a limit
// in current_memory_limits(). The render command calls it before the scene loads and again
// once it is loaded.
void check_render_memory(const RenderPlan& plan);

}  // namespace lr
