#include "app/aperture_mask.h"

#include <filesystem>

#include "core/error.h"
#include "io/image_io.h"

namespace lr {

std::shared_ptr<const TransmissionMask> load_aperture_mask(const std::string& spec) {
  if (spec.empty()) throw InputError::for_option("--aperture-mask", std::string("empty value (a grey image file or ") +
                                                                        TransmissionMask::builtin_names() + ")");
  if (TransmissionMask::is_builtin(spec)) return std::make_shared<const TransmissionMask>(TransmissionMask::make_builtin(spec));
  std::error_code ec;
  if (!std::filesystem::is_regular_file(spec, ec))
    throw InputError::for_option("--aperture-mask", "no such file " + quote_input(spec, 200) + " (built-in masks: " +
                                                        TransmissionMask::builtin_names() + ")");
  LoadedImage image;
  try {
    image = read_image(spec);
  } catch (const InputError& e) {
    throw InputError::for_option("--aperture-mask", e.what());
  }
  const size_t n = size_t(image.width) * size_t(image.height), c = size_t(image.channels);
  if (n == 0 || c == 0) throw InputError::for_option("--aperture-mask", spec + ": the image is empty");
  // read_image keeps 8- and 16-bit files in their precision; a transmission is the stored
  // value as a fraction of full scale (no sRGB decoding: the mask is data, not colour).
  const auto channel = [&](size_t k) {
    if (!image.pixels8.empty()) return unorm8_value(image.pixels8[k]);
    if (!image.pixels16.empty()) return unorm16_value(image.pixels16[k]);
    return image.pixels[k];
  };
  std::vector<float> values(n);
  for (size_t i = 0; i < n; ++i)  // colour masks: their luminance (Rec. 709 weights)
    values[i] = c >= 3 ? 0.2126f * channel(i * c) + 0.7152f * channel(i * c + 1) + 0.0722f * channel(i * c + 2)
                       : channel(i * c);
  return std::make_shared<const TransmissionMask>(image.width, image.height, std::move(values), spec);
}

}  // namespace lr
