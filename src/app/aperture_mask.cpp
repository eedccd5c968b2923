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
    throw InputError::for_option("--aperture-mask", "no such file '" + spec + "' (built-in masks: " +
                                                        TransmissionMask::builtin_names() + ")");
  LoadedImage image;
  try {
    image = read_image(spec);
  } catch (const InputError& e) {
    throw InputError::for_option("--aperture-mask", e.what());
  }
  const size_t n = size_t(image.width) * size_t(image.height), c = size_t(image.channels);
  if (n == 0 || c == 0) throw InputError::for_option("--aperture-mask", spec + ": the image is empty");
  std::vector<float> values(n);
  for (size_t i = 0; i < n; ++i) {
    const float* p = &image.pixels[i * c];
    values[i] = c >= 3 ? 0.2126f * p[0] + 0.7152f * p[1] + 0.0722f * p[2] : p[0];
  }
  return std::make_shared<const TransmissionMask>(image.width, image.height, std::move(values), spec);
}

}  // namespace lr
