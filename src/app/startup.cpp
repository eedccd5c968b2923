#include "app/startup.h"

#include <cmath>
#include <cstdio>

#include "app/render_stats.h"

namespace lr {

namespace {
double g_cpu_s_before_main = NAN;
double g_resident_mb_at_main = NAN;
}  // namespace

void note_main_entry() {
  g_cpu_s_before_main = process_cpu_seconds();
  g_resident_mb_at_main = resident_mb_now();
}

double cpu_s_before_main() { return g_cpu_s_before_main; }
double resident_mb_at_main() { return g_resident_mb_at_main; }

double resident_mb_now() {
  std::FILE* f = std::fopen("/proc/self/status", "r");
  if (!f) return NAN;
  double mb = NAN;
  char line[256];
  while (std::fgets(line, sizeof line, f)) {
    long kb = 0;
    if (std::sscanf(line, "VmRSS: %ld kB", &kb) == 1) {
      mb = double(kb) / 1024.0;
      break;
    }
  }
  std::fclose(f);
  return mb;
}

}  // namespace lr
