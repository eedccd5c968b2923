// Output files that never clobber what is not a file of ours (issue 14):
//  - a path that does not exist, or names a regular file, is written to a hidden temporary
//    in the same folder and renamed over it when complete, so no reader ever sees half a
//    file and a failed write leaves the old file (or nothing) behind;
//  - a symbolic link, a character device (/dev/null, a terminal) or a FIFO is written
//    through: opened and written in place, never replaced (`--stats /dev/stdout` works,
//    a link stays a link);
//  - a directory, a block device or a socket is refused.
// Every failure (a missing or read-only folder, a full disk) is an InputError naming the path.
#pragma once
#include <string>
#include <string_view>

namespace lr {

enum class OutputKind { Replace, WriteThrough };

// What writing `path` would do; throws InputError(FileLoc{path}) for a refused kind.
OutputKind classify_output(const std::string& path);

// Before any work: throws InputError(FileLoc{path}) unless `path` can be written. For a
// path to be replaced, the nearest existing folder on its way must be a folder in which a
// file can be created: the very temporary name the write will use is tried there
// (permissions alone do not show a read-only file system, root passes every permission
// check, and a name can be too long for the file system). Folders that do not exist yet are
// for the caller to create; their names are checked, and a symbolic link to nothing on the
// way is refused. Devices and FIFOs are checked for write permission only (opening a FIFO
// would block until a reader comes).
void check_output_writable(const std::string& path);

// One output being written. Not committed (an exception, a return before commit): the
// temporary is removed; a written-through target keeps what was written.
class OutputFile {
 public:
  explicit OutputFile(const std::string& path);  // throws InputError
  ~OutputFile();
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;

  void write(std::string_view bytes);  // throws InputError (a full disk says so)
  void commit();                       // closes and renames into place; throws InputError
  const std::string& path() const { return m_path; }

 private:
  [[noreturn]] void fail(const std::string& action, int error_number);
  void close_fd();
  std::string m_path;
  std::string m_temporary;  // empty when written through
  int m_fd = -1;
};

// The whole file at once.
void write_output_file(const std::string& path, std::string_view bytes);

// The temporary name (no folder) under which `final_path` is written before the rename:
// ".STEM.lrtmp-PID.EXT", the stem cut so that the name fits a file system's 255 bytes.
std::string temporary_name_for(const std::string& final_path);
// Temporary outputs: registered while they exist, so `main` can remove them on failure.
std::string temporary_path_for(const std::string& final_path);
void remove_registered_temporaries();
// Removes every registered temporary and ends the process at once with `status` (a second
// SIGINT/SIGTERM, issue 13); callable from any thread, never returns, runs no destructors.
[[noreturn]] void exit_removing_temporaries(int status);

}  // namespace lr
