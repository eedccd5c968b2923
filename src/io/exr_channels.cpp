#include "io/exr_channels.h"

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <filesystem>

#include "core/error.h"
#include "io/output_file.h"

namespace lr {
namespace fs = std::filesystem;

void write_uint_exr(const std::string& path, int width, int height, const std::vector<std::string>& channels,
                    const ImageMetadata& metadata,
                    const std::function<void(int y0, int y1, std::span<uint32_t> out)>& fill) {
  LR_CHECK(width > 0 && height > 0 && !channels.empty());
  OIIO::ImageSpec spec(width, height, int(channels.size()), OIIO::TypeDesc::UINT32);
  spec.channelnames = channels;
  spec.attribute("compression", "zip");
  for (const auto& [name, value] : metadata.strings) spec.attribute(name, value);
  for (const auto& [name, value] : metadata.floats) spec.attribute(name, value);
  for (const auto& [name, value] : metadata.ints) spec.attribute(name, value);

  // As output_file.h: a regular file (or none) is replaced through a temporary; a link, a
  // device or a FIFO is written through; a folder is refused. Streamed in strips to the file
  // (not encoded in memory first, as OutputFile would need): a 4K shard is 531 MB of sums.
  const bool replace = classify_output(path) == OutputKind::Replace;
  const std::string tmp = replace ? temporary_path_for(path) : path;
  auto fail = [&](const std::string& why) {
    std::error_code ec;
    if (replace) fs::remove(tmp, ec);
    throw InputError(FileLoc{path}, "cannot write file: " + (why.empty() ? std::string("unknown error") : why));
  };
  {
    auto out = OIIO::ImageOutput::create("exr");
    if (!out || !out->open(tmp, spec)) fail(out ? out->geterror() : OIIO::geterror());
    std::vector<uint32_t> strip(size_t(kExrStripRows) * size_t(width) * channels.size());
    for (int y0 = 0; y0 < height; y0 += kExrStripRows) {
      const int y1 = std::min(height, y0 + kExrStripRows);
      const std::span<uint32_t> rows(strip.data(), size_t(y1 - y0) * size_t(width) * channels.size());
      fill(y0, y1, rows);
      if (!out->write_scanlines(y0, y1, 0, OIIO::TypeDesc::UINT32, rows.data())) fail(out->geterror());
    }
    if (!out->close()) fail(out->geterror());
  }
  if (!replace) return;
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) fail(ec.message());
}

ImageMetadata read_image_metadata(const std::string& path, const std::string& prefix) {
  auto in = OIIO::ImageInput::open(path);
  if (!in) throw InputError(FileLoc{path}, "cannot read image: " + OIIO::geterror());
  ImageMetadata md;
  for (const OIIO::ParamValue& p : in->spec().extra_attribs) {
    const std::string name = p.name().string();
    if (name.rfind(prefix, 0) != 0) continue;
    if (p.type() == OIIO::TypeString) md.strings.emplace_back(name, p.get_string());
    else if (p.type() == OIIO::TypeFloat) md.floats.emplace_back(name, p.get_float());
    else if (p.type() == OIIO::TypeInt) md.ints.emplace_back(name, p.get_int());
  }
  return md;
}

struct UintExrReader::Impl {
  std::unique_ptr<OIIO::ImageInput> in;
  std::vector<size_t> file_channel;  // for each requested channel, its index in the file
  std::vector<uint32_t> buffer;      // rows in the file's channel order
};

UintExrReader::UintExrReader(const std::string& path, const std::vector<std::string>& channels)
    : m_impl(std::make_unique<Impl>()), m_path(path), m_channels(channels.size()) {
  m_impl->in = OIIO::ImageInput::open(path);
  if (!m_impl->in) throw InputError(FileLoc{path}, "cannot read image: " + OIIO::geterror());
  const OIIO::ImageSpec& spec = m_impl->in->spec();
  // OpenEXR stores channels sorted by name: find each requested one.
  bool ok = std::string(m_impl->in->format_name()) == "openexr" && spec.format == OIIO::TypeDesc::UINT32 &&
            spec.channelnames.size() == channels.size();
  for (size_t c = 0; ok && c < channels.size(); ++c) {
    const auto at = std::find(spec.channelnames.begin(), spec.channelnames.end(), channels[c]);
    ok = at != spec.channelnames.end();
    if (ok) m_impl->file_channel.push_back(size_t(at - spec.channelnames.begin()));
  }
  if (!ok)
    throw InputError(FileLoc{path}, "not a lensrender partial render (expected " + std::to_string(channels.size()) +
                                        " integer channels " + channels.front() + "...)");
  m_width = spec.width;
  m_height = spec.height;
}

UintExrReader::~UintExrReader() = default;

void UintExrReader::read_rows(int y0, int y1, std::span<uint32_t> out) {
  LR_CHECK(0 <= y0 && y0 < y1 && y1 <= m_height && out.size() == size_t(y1 - y0) * size_t(m_width) * m_channels);
  m_impl->buffer.resize(out.size());
  if (!m_impl->in->read_scanlines(0, 0, y0, y1, 0, 0, int(m_channels), OIIO::TypeDesc::UINT32, m_impl->buffer.data()))
    throw InputError(FileLoc{m_path}, "cannot decode image: " + m_impl->in->geterror());
  const std::vector<size_t>& from = m_impl->file_channel;
  for (size_t pixel = 0; pixel < out.size(); pixel += m_channels)
    for (size_t c = 0; c < m_channels; ++c) out[pixel + c] = m_impl->buffer[pixel + from[c]];
}

}  // namespace lr
