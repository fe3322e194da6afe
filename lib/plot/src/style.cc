#include "style.h"

namespace sextant::plot {

void SetFont(cairo_t* cr, double size, bool bold) {
  cairo_select_font_face(cr, kFontFamily, CAIRO_FONT_SLANT_NORMAL,
                         bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size);
}

double TextWidth(cairo_t* cr, const std::string& text) {
  cairo_text_extents_t extents;
  cairo_text_extents(cr, text.c_str(), &extents);
  return extents.x_advance;
}

double LineHeight(cairo_t* cr) {
  cairo_font_extents_t extents;
  cairo_font_extents(cr, &extents);
  return extents.ascent + extents.descent;
}

void DrawText(cairo_t* cr, const std::string& text, double x, double y, double halign,
              VAlign valign) {
  cairo_font_extents_t font;
  cairo_font_extents(cr, &font);
  double baseline = y;
  switch (valign) {
    case VAlign::kTop:
      baseline = y + font.ascent;
      break;
    case VAlign::kMiddle:
      baseline = y + (font.ascent - font.descent) / 2;
      break;
    case VAlign::kBottom:
      baseline = y - font.descent;
      break;
  }
  cairo_move_to(cr, x - halign * TextWidth(cr, text), baseline);
  cairo_show_text(cr, text.c_str());
}

}  // namespace sextant::plot
