// `lensrender [render] [options] SCENE`: validates every option, loads the scene and its
// BVH once, renders one image or a sweep series, writes images with metadata, a contact
// sheet for a series, optional --stats JSON, and prints a summary line.
#pragma once
#include <chrono>
#include <string>
#include <vector>

#include "app/options.h"

namespace lr {

// Throws InputError for bad input (main prints it and exits 2); any other exception is a
// failure (exit 1). Files this run wrote are removed again when it throws. `start` is the
// program start, for wall_s.
void run_render_command(const RenderOptions& options, std::chrono::steady_clock::time_point start);

// Output files for one image: BASE.exr + BASE.png, or exactly `output` when it carries an
// image extension. `suffix` (a sweep point's "_film36.36") goes before the extension.
std::vector<std::string> output_paths_for(const std::string& output, const std::string& suffix);
// The base (without an image extension) used for sweep names and the contact sheet.
std::string output_base(const std::string& output);
// Does `path` end in an image extension lensrender writes (.exr .png .tif .hdr .jpg ...)?
bool has_image_extension(const std::string& path);

}  // namespace lr
