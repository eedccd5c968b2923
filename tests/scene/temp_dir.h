// A fresh folder per test, removed afterwards.
#pragma once
#include <unistd.h>

#include <filesystem>
#include <string>

namespace lr::test {

class TempDir {
 public:
  explicit TempDir(const std::string& name)
      : m_path(std::filesystem::temp_directory_path() / ("lr_scene_test_" + std::to_string(::getpid()) + "_" + name)) {
    std::filesystem::remove_all(m_path);
    std::filesystem::create_directories(m_path);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(m_path, ec);
  }
  std::string file(const std::string& name) const { return (m_path / name).string(); }

 private:
  std::filesystem::path m_path;
};

}  // namespace lr::test
