#include "app/memory_budget.h"

#include <sys/resource.h>
#include <unistd.h>

#include <charconv>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "app/render_plan.h"
#include "core/error.h"
#include "core/image.h"
#include "render/accumulator.h"

namespace lr {
namespace fs = std::filesystem;

namespace {

std::string read_text(const fs::path& path) {
  std::ifstream in(path);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// "5.6 GiB", "212 MiB".
std::string format_bytes(uint64_t bytes) {
  char buffer[32];
  const double mib = double(bytes) / (1 << 20);
  if (mib >= 1024)
    std::snprintf(buffer, sizeof buffer, "%.1f GiB", mib / 1024);
  else
    std::snprintf(buffer, sizeof buffer, "%.0f MiB", mib);
  return buffer;
}

// This process's virtual and resident size, from /proc/self/statm (in pages).
struct MemoryInUse {
  uint64_t virtual_bytes = 0, resident_bytes = 0;
};
MemoryInUse memory_in_use() {
  std::ifstream statm("/proc/self/statm");
  uint64_t size_pages = 0, resident_pages = 0;
  statm >> size_pages >> resident_pages;
  const auto page = uint64_t(::sysconf(_SC_PAGESIZE));
  return {size_pages * page, resident_pages * page};
}

}  // namespace

RenderMemoryEstimate estimate_render_memory(int width_px, int height_px, int aov_slots, int aov_channels) {
  const uint64_t pixels = uint64_t(width_px) * uint64_t(height_px);
  // The developed image (float RGB) is made while the sums live, and the writer needs about
  // twice its size again (8-bit sRGB bytes for a PNG, OpenEXR's line buffers and
  // compression): the peak virtual size grew by 91 to 103 bytes per pixel from 2000x2000 to
  // 5000x5000 (Release, EXR and PNG), 100 here. The exit-pupil tables do not grow with the
  // image: at most 95 MB measured (a dispersive lens, three wavelength bands, with a 6-blade
  // iris), 128 MiB allowed. Worker threads' malloc arenas reserve address space beyond this
  // (about 370 MB on 2 cores), so a render within some 10% of an address-space limit can
  // still run out.
  // AOVs: their sums beside the colour's, and their developed channels twice (the AOV image,
  // the EXR writer's interleaved copy of colour and AOVs).
  const uint64_t aov_image_bytes = aov_channels > 0 ? 2 * pixels * uint64_t(aov_channels + 3) * sizeof(float) : 0;
  return {.film_sums_bytes = pixels * (sizeof(PixelSums) + uint64_t(aov_slots) * sizeof(FixedSum)),
          .image_bytes = 3 * pixels * sizeof(Rgb) + aov_image_bytes,
          .pupil_tables_bytes = uint64_t(128) << 20};
}

std::optional<uint64_t> parse_cgroup_memory_limit(const std::string& text) {
  const size_t end = text.find_last_not_of(" \n");
  if (end == std::string::npos) return std::nullopt;
  uint64_t bytes = 0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + end + 1, bytes);
  // cgroup v1 writes "no limit" as 2^63 - 1 rounded down to a page.
  if (ec != std::errc() || ptr != text.data() + end + 1 || bytes >= (uint64_t(1) << 62)) return std::nullopt;
  return bytes;
}

std::optional<MemoryLimit> find_cgroup_memory_limit(const std::string& proc_self_cgroup,
                                                    const std::string& cgroup_root) {
  std::optional<MemoryLimit> tightest;
  auto consider = [&](const fs::path& file) {
    std::error_code ec;
    if (!fs::is_regular_file(file, ec)) return;
    const std::optional<uint64_t> bytes = parse_cgroup_memory_limit(read_text(file));
    if (bytes && (!tightest || *bytes < tightest->bytes))
      tightest = MemoryLimit{
          .bytes = *bytes, .counts_address_space = false, .name = "the cgroup memory limit (" + file.string() + ")"};
  };
  // Lines "ID:CONTROLLERS:PATH": "0::PATH" for v2, "N:...memory...:PATH" for v1's memory
  // controller. A limit of an ancestor applies to its descendants.
  std::istringstream lines(proc_self_cgroup);
  for (std::string line; std::getline(lines, line);) {
    const size_t first = line.find(':'), second = line.find(':', first + 1);
    if (first == std::string::npos || second == std::string::npos) continue;
    const std::string controllers = line.substr(first + 1, second - first - 1);
    const fs::path path = fs::path(line.substr(second + 1)).relative_path();
    const bool v2 = line.substr(0, first) == "0" && controllers.empty();
    bool memory_v1 = false;
    std::istringstream names(controllers);
    for (std::string name; std::getline(names, name, ',');) memory_v1 = memory_v1 || name == "memory";
    if (!v2 && !memory_v1) continue;
    const fs::path root = v2 ? fs::path(cgroup_root) : fs::path(cgroup_root) / "memory";
    const char* file = v2 ? "memory.max" : "memory.limit_in_bytes";
    for (fs::path p = path;; p = p.parent_path()) {
      consider(root / p / file);
      if (p.empty()) break;
    }
  }
  return tightest;
}

std::vector<MemoryLimit> current_memory_limits() {
  std::vector<MemoryLimit> limits;
  rlimit address_space{};
  if (::getrlimit(RLIMIT_AS, &address_space) == 0 && address_space.rlim_cur != RLIM_INFINITY)
    limits.push_back({.bytes = uint64_t(address_space.rlim_cur),
                      .counts_address_space = true,
                      .name = "the address-space limit (ulimit -v, RLIMIT_AS)"});
  if (auto cgroup = find_cgroup_memory_limit(read_text("/proc/self/cgroup"), "/sys/fs/cgroup"))
    limits.push_back(*cgroup);
  return limits;
}

void check_render_memory(const RenderPlan& plan) {
  const AovLayout aovs(plan.settings.aovs);
  const RenderMemoryEstimate estimate =
      estimate_render_memory(plan.width, plan.height, aovs.slots(), int(aovs.channel_names().size()));
  const MemoryInUse in_use = memory_in_use();
  for (const MemoryLimit& limit : current_memory_limits()) {
    const uint64_t used = limit.counts_address_space ? in_use.virtual_bytes : in_use.resident_bytes;
    if (used + estimate.total() <= limit.bytes) continue;
    throw InputError::for_option(
        "--resolution", "a " + std::to_string(plan.width) + "x" + std::to_string(plan.height) + " render needs about " +
                            format_bytes(used + estimate.total()) + " of memory (film sums " +
                            format_bytes(estimate.film_sums_bytes) + ", image " + format_bytes(estimate.image_bytes) +
                            ", pupil tables " + format_bytes(estimate.pupil_tables_bytes) + ", in use " +
                            format_bytes(used) + "), more than " + limit.name + " of " + format_bytes(limit.bytes) +
                            "; use a smaller --resolution or raise the limit");
  }
}

}  // namespace lr
