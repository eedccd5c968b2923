#include "app/aperture_mask.h"

#include <CLI/CLI.hpp>

#include "core/error.h"
#include "io/image_io.h"

namespace lr {

CLI::Validator aperture_mask_value() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        // Empty is how RenderOptions and LensToolOptions say "no mask": given, it would be
        // ignored without a word.
        if (text.empty()) return std::string("empty value (a grey image file or ") + TransmissionMask::builtin_names() + ")";
        return {};
      },
      "FILE|NAME");
}

std::shared_ptr<const TransmissionMask> load_aperture_mask(const std::string& spec) {
  if (TransmissionMask::is_builtin(spec)) return std::make_shared<const TransmissionMask>(TransmissionMask::make_builtin(spec));
  if (const std::string problem = input_file_problem(spec); !problem.empty()) {
    const bool missing = problem == "no such file";
    throw InputError::for_option("--aperture-mask", problem + " " + quote_input(spec, 200) +
                                                        (missing ? " (built-in masks: " + std::string(TransmissionMask::builtin_names()) + ")" : ""));
  }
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
