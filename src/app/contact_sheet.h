// Contact sheet of a sweep (issue 5): the images of a series side by side, each with its
// label (film distance, stop diameter, f-number, focus distance) drawn with a built-in
// 5x7 bitmap font, so no font file is needed (OIIO's render_text needs FreeType and a
// TrueType font on disk, which a fresh machine need not have).
#pragma once
#include <string>
#include <vector>

#include "core/image.h"

namespace lr {

struct ContactSheetEntry {
  const ImageRgb* image = nullptr;
  std::vector<std::string> label_lines;  // drawn below the thumbnail, upper-cased
};

struct ContactSheetLayout {
  int columns = 1;
  int max_thumbnail_width_px = 256;  // larger images are shrunk with make_thumbnail
  int padding_px = 6;
  float background = 0.02f;          // linear grey of the margins (display value, pre-exposure)
};

// Shrinks by the smallest whole factor (box filter) that makes the width <= max_width_px.
ImageRgb make_thumbnail(const ImageRgb& image, int max_width_px);

// Returns a display-referred image (thumbnails multiplied by `exposure_scale`, labels white
// at 1.0) to be written with an exposure scale of 1. All entries must have the same size.
ImageRgb make_contact_sheet(const std::vector<ContactSheetEntry>& entries, float exposure_scale,
                            const ContactSheetLayout& layout = {});

// Draws `text` (upper-cased; unknown characters as a hollow box) with its top-left corner at
// (x, y), each font pixel `scale` x `scale` image pixels. Clipped to the image.
void draw_text(ImageRgb& image, int x, int y, const std::string& text, Rgb color, int scale = 1);
// Width in pixels of one line of `text` at `scale` (6-pixel advance, no trailing gap).
int text_width_px(const std::string& text, int scale = 1);
inline constexpr int kGlyphWidth = 5, kGlyphHeight = 7, kGlyphAdvance = 6, kLineAdvance = 9;

}  // namespace lr
