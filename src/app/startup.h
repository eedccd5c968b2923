// Start-up figures for --stats (issue 22): what a process pays before its first sample,
// which every shard of a cluster render pays again.
#pragma once

namespace lr {

// Records, at main's entry, the process's CPU time so far (the dynamic loader mapping and
// relocating every library, and the static constructors: before main nothing else runs)
// and its resident memory. Call it first thing in main; a process that never calls it
// (the Python module) reports both as unknown.
void note_main_entry();
// NaN when note_main_entry was not called.
double cpu_s_before_main();
double resident_mb_at_main();

// This process's resident set now (VmRSS of /proc/self/status), MB; NaN where unavailable.
double resident_mb_now();

}  // namespace lr
