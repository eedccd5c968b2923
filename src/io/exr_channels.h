// EXR files of 32-bit unsigned integer channels with metadata: the exact fixed-point sums of
// partial renders (shards, checkpoints). Written and read in strips of rows, so an image never
// needs a second full-size buffer; written to a temporary and renamed, as image_io does.
#pragma once
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "io/image_io.h"

namespace lr {

inline constexpr int kExrStripRows = 64;

// fill(y0, y1, out) writes rows [y0, y1) into out: (y1 - y0) * width * channels values,
// interleaved by channel. Throws InputError naming `path` when it cannot be written.
void write_uint_exr(const std::string& path, int width, int height, const std::vector<std::string>& channels,
                    const ImageMetadata& metadata,
                    const std::function<void(int y0, int y1, std::span<uint32_t> out)>& fill);

// Every attribute of an image file whose name starts with `prefix`, by type (string, float, int).
ImageMetadata read_image_metadata(const std::string& path, const std::string& prefix);

class UintExrReader {
 public:
  // Throws InputError naming `path` unless it is an EXR with exactly `channels` UINT channels.
  UintExrReader(const std::string& path, const std::vector<std::string>& channels);
  ~UintExrReader();
  UintExrReader(const UintExrReader&) = delete;
  UintExrReader& operator=(const UintExrReader&) = delete;
  int width() const { return m_width; }
  int height() const { return m_height; }
  // Rows [y0, y1) into out, as write_uint_exr's fill; InputError when the file is damaged.
  void read_rows(int y0, int y1, std::span<uint32_t> out);

 private:
  struct Impl;
  std::unique_ptr<Impl> m_impl;
  std::string m_path;
  int m_width = 0, m_height = 0;
  size_t m_channels = 0;
};

}  // namespace lr
