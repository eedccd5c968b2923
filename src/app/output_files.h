// The render command's output files: names for one image or a series point, checks before
// the render (writable, never an input, never twice), atomic text writes, and the list of
// what a run has written, which a failure reports and keeps.
#pragma once
#include <string>
#include <vector>

namespace lr {

// Output files for one image: BASE.exr + BASE.png, or exactly `output` when it carries an
// image extension. `suffix` (a sweep point's "_film36.36") goes before the extension.
std::vector<std::string> output_paths_for(const std::string& output, const std::string& suffix);
// The base (without an image extension) used for sweep names and the contact sheet.
std::string output_base(const std::string& output);
// Does `path` end in an image extension lensrender writes (.exr .png .tif .hdr .jpg ...)?
bool has_image_extension(const std::string& path);

// One file the run will write, with the option that named it (for messages).
struct OutputEntry {
  std::string option;
  std::string path;
};

// Throws InputError::for_option when an output is one of `inputs` or appears twice (paths
// compared after resolving ".", ".." and symbolic links).
void check_outputs_against(const std::vector<OutputEntry>& outputs, const std::vector<std::string>& inputs);
// Before the render: `path` can be written (io/output_file.h check_output_writable: a file
// can be created in the nearest existing folder, or a device, FIFO or link written through);
// InputError naming `option` and the path otherwise.
void check_writable(const std::string& option, const std::string& path);

// Through OutputFile (a temporary renamed over a new path or regular file, or written
// through a device, FIFO or link; InputError naming `path` on failure, nothing left behind).
void write_text_atomically(const std::string& path, const std::string& text);

// The files a run has finished writing, in order. They stay when a later step fails (a
// series' contact sheet, --stats): a finished image is never removed because another output
// failed, and each was renamed into place complete, so what it replaced is only ever
// replaced by a whole new file (issue 25).
class WrittenFiles {
 public:
  void add(const std::string& path) { m_paths.push_back(path); }
  const std::vector<std::string>& paths() const { return m_paths; }

 private:
  std::vector<std::string> m_paths;
};

// Call inside a catch block: rethrows the exception being handled with the files already
// written (kept) appended to its message, an InputError as an InputError (exit 2) and any
// other std::exception as std::runtime_error (exit 1); as it is when nothing was written.
[[noreturn]] void rethrow_listing_written(const WrittenFiles& written);

}  // namespace lr
