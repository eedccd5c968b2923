#include "io/output_file.h"

#include <fcntl.h>
#include <limits.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <vector>

#include "core/error.h"

namespace lr {
namespace {

namespace fs = std::filesystem;

std::mutex g_temporaries_mutex;
std::vector<std::string> g_temporaries;  // registered, not yet renamed or removed

void unregister_temporary(const std::string& tmp) {
  std::lock_guard lock(g_temporaries_mutex);
  std::erase(g_temporaries, tmp);
}

std::string describe_errno(int error_number) {
  if (error_number == ENOSPC) return "no space left on the device (the disk is full)";
  if (error_number == EDQUOT) return "disk quota exceeded";
  return std::strerror(error_number);
}

const char* refused_kind(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return nullptr;
}

// The folder a new file at `path` lands in: its nearest part that exists, and the names of
// the folders still to be created below it (outermost first). A part that exists as a
// symbolic link to nothing is refused here: the folders could not be created through it
// (create_directories fails after the render with a filesystem error).
struct FolderOnTheWay {
  fs::path existing;
  std::vector<std::string> to_create;
};
FolderOnTheWay nearest_existing_folder(const std::string& path) {
  FolderOnTheWay way;
  fs::path dir = fs::absolute(path).parent_path();
  std::error_code ec;
  while (!dir.empty() && dir != dir.parent_path()) {
    if (fs::exists(dir, ec)) break;
    if (fs::is_symlink(fs::symlink_status(dir, ec)))
      throw InputError(FileLoc{path}, "cannot create the file: '" + dir.string() + "' is a symbolic link to '" +
                                          fs::read_symlink(dir, ec).string() + "', which does not exist");
    way.to_create.insert(way.to_create.begin(), dir.filename().string());
    dir = dir.parent_path();
  }
  way.existing = dir;
  return way;
}

// NAME_MAX and PATH_MAX of Linux file systems (ext4, XFS, NFS, tmpfs, Lustre): a longer name
// fails with ENAMETOOLONG, which the probe below would only show for the probe's own name.
constexpr size_t kMaxNameBytes = NAME_MAX;
constexpr size_t kMaxPathBytes = PATH_MAX - 1;

void check_name_length(const std::string& path, const std::string& name, const char* what) {
  if (name.size() > kMaxNameBytes)
    throw InputError(FileLoc{path}, std::string("cannot create the file: ") + what + " is " +
                                        std::to_string(name.size()) + " bytes long; a file name may have at most " +
                                        std::to_string(kMaxNameBytes));
}

}  // namespace

OutputKind classify_output(const std::string& path) {
  struct stat link_info {};
  if (::lstat(path.c_str(), &link_info) != 0) return OutputKind::Replace;  // a new file
  if (S_ISREG(link_info.st_mode)) return OutputKind::Replace;
  struct stat info {};
  // A link is written through to what it names; a dangling one creates its target.
  if (S_ISLNK(link_info.st_mode) && ::stat(path.c_str(), &info) != 0) return OutputKind::WriteThrough;
  const mode_t mode = S_ISLNK(link_info.st_mode) ? info.st_mode : link_info.st_mode;
  if (const char* kind = refused_kind(mode))
    throw InputError(FileLoc{path}, std::string("is ") + kind + "; refusing to write an output onto it");
  return OutputKind::WriteThrough;
}

void check_output_writable(const std::string& path) {
  if (classify_output(path) == OutputKind::WriteThrough) {
    struct stat info {};
    if (::stat(path.c_str(), &info) == 0 && ::access(path.c_str(), W_OK) != 0)
      throw InputError(FileLoc{path}, "cannot write: " + describe_errno(errno));
    return;
  }
  const FolderOnTheWay way = nearest_existing_folder(path);
  const fs::path& dir = way.existing;
  std::error_code ec;
  if (dir.empty() || !fs::is_directory(dir, ec))
    throw InputError(FileLoc{path}, "cannot create the file: '" + dir.string() + "' is not a directory");
  for (const std::string& folder : way.to_create) check_name_length(path, folder, ("the folder name '" + folder + "'").c_str());
  check_name_length(path, fs::path(path).filename().string(), "its name");
  // The name the file is written under first (temporary_name_for), tried where it will be
  // created: a read-only mount or a folder without write permission fails here, also for
  // root, and so does a temporary name that would be too long.
  const std::string temporary = temporary_name_for(path);
  if (path.size() > kMaxPathBytes || (fs::path(path).parent_path() / temporary).string().size() > kMaxPathBytes)
    throw InputError(FileLoc{path}, "cannot create the file: the path is longer than " + std::to_string(kMaxPathBytes) +
                                        " bytes");
  const std::string probe = way.to_create.empty() ? (fs::path(path).parent_path() / temporary).string()
                                                  : (dir / temporary).string();
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0)
    throw InputError(FileLoc{path}, "cannot create a file in '" + dir.string() + "': " + describe_errno(errno));
  ::close(fd);
  ::unlink(probe.c_str());
}

OutputFile::OutputFile(const std::string& path) : m_path(path) {
  const OutputKind kind = classify_output(path);
  if (kind == OutputKind::WriteThrough) {
    m_fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_NOCTTY | O_CLOEXEC, 0666);
    if (m_fd < 0) fail("cannot open", errno);
    return;
  }
  m_temporary = temporary_path_for(path);
  m_fd = ::open(m_temporary.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
  if (m_fd < 0) fail("cannot create", errno);
}

OutputFile::~OutputFile() {
  close_fd();
  if (!m_temporary.empty()) {
    ::unlink(m_temporary.c_str());
    unregister_temporary(m_temporary);
  }
}

void OutputFile::close_fd() {
  if (m_fd >= 0) ::close(m_fd);
  m_fd = -1;
}

void OutputFile::fail(const std::string& action, int error_number) {
  close_fd();
  if (!m_temporary.empty()) {
    ::unlink(m_temporary.c_str());
    unregister_temporary(m_temporary);
    m_temporary.clear();
  }
  throw InputError(FileLoc{m_path}, action + ": " + describe_errno(error_number));
}

void OutputFile::write(std::string_view bytes) {
  LR_CHECK(m_fd >= 0);
  while (!bytes.empty()) {
    const ssize_t n = ::write(m_fd, bytes.data(), bytes.size());
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) fail("cannot write", n < 0 ? errno : ENOSPC);
    bytes.remove_prefix(size_t(n));
  }
}

void OutputFile::commit() {
  LR_CHECK(m_fd >= 0);
  // close() reports errors that write() deferred (NFS, quotas).
  const int fd = m_fd;
  m_fd = -1;
  if (::close(fd) != 0) fail("cannot write", errno);
  if (m_temporary.empty()) return;
  if (::rename(m_temporary.c_str(), m_path.c_str()) != 0) fail("cannot write", errno);
  unregister_temporary(m_temporary);
  m_temporary.clear();
}

void write_output_file(const std::string& path, std::string_view bytes) {
  OutputFile out(path);
  out.write(bytes);
  out.commit();
}

std::string temporary_name_for(const std::string& final_path) {
  const fs::path p(final_path);
  // Hidden, keeps the extension (so anyone looking at the folder can tell what it is), and
  // made of the process id alone, so that check_output_writable can try the very name before
  // the render (a process writes its outputs one at a time; OutputFile opens it O_EXCL).
  const std::string tag = ".lrtmp-" + std::to_string(::getpid());
  std::string stem = p.stem().string(), extension = p.extension().string();
  // A final name near the limit (a 250-byte base) keeps its temporary within it: the stem
  // is cut, at a UTF-8 character boundary.
  const size_t fixed = 1 + tag.size() + extension.size();
  if (fixed > kMaxNameBytes) {
    stem.clear();
    extension.resize(kMaxNameBytes - 1 - tag.size());
  } else if (stem.size() > kMaxNameBytes - fixed) {
    size_t cut = kMaxNameBytes - fixed;
    while (cut > 0 && (static_cast<unsigned char>(stem[cut]) & 0xc0) == 0x80) --cut;
    stem.resize(cut);
  }
  return "." + stem + tag + extension;
}

std::string temporary_path_for(const std::string& final_path) {
  // Same folder, so the rename is atomic.
  const std::string tmp = (fs::path(final_path).parent_path() / temporary_name_for(final_path)).string();
  std::lock_guard lock(g_temporaries_mutex);
  g_temporaries.push_back(tmp);
  return tmp;
}

void remove_registered_temporaries() {
  std::lock_guard lock(g_temporaries_mutex);
  for (const std::string& tmp : g_temporaries) ::unlink(tmp.c_str());
  g_temporaries.clear();
}

void exit_removing_temporaries(int status) {
  // The lock is never released: no temporary is registered (or created) after this. One
  // registered just before may not exist yet (its writer registers, then creates it), so
  // the list is removed twice, 50 ms apart.
  g_temporaries_mutex.lock();
  for (int round = 0; round < 2; ++round) {
    for (const std::string& tmp : g_temporaries) ::unlink(tmp.c_str());
    if (round == 0) ::usleep(50000);
  }
  ::_exit(status);
}

}  // namespace lr
