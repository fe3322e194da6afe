// The look of a chart (colours, fonts, sizes, markers) and the cairo text helpers that layout
// and drawing share.
#pragma once

#include <cairo.h>

#include <array>
#include <string>

namespace sextant::plot {

struct Rgb {
  double r, g, b;
};

constexpr Rgb Hex(unsigned rgb) {
  return {static_cast<double>((rgb >> 16) & 0xFFu) / 255.0,
          static_cast<double>((rgb >> 8) & 0xFFu) / 255.0,
          static_cast<double>(rgb & 0xFFu) / 255.0};
}

// Okabe & Ito's colour-blind-safe palette, ordered so that the first colours read best on white.
inline constexpr std::array<Rgb, 8> kPalette = {
    Hex(0x0072B2),  // blue
    Hex(0xE69F00),  // orange
    Hex(0x009E73),  // bluish green
    Hex(0xD55E00),  // vermillion
    Hex(0xCC79A7),  // reddish purple
    Hex(0x56B4E9),  // sky blue
    Hex(0xF0E442),  // yellow
    Hex(0x000000),  // black
};
inline constexpr Rgb kInk = Hex(0x222222);
inline constexpr Rgb kGrid = Hex(0xE3E3E3);
inline constexpr Rgb kErrorInk = Hex(0x333333);

inline constexpr const char* kFontFamily = "sans-serif";
inline constexpr double kTitleSize = 16;
inline constexpr double kLabelSize = 14;
inline constexpr double kTickSize = 12;
inline constexpr double kLegendSize = 12;
inline constexpr double kPad = 10;
inline constexpr double kTickLength = 5;
inline constexpr double kMarkerRadius = 3.5;

enum class Marker { kCircle, kSquare, kTriangleUp, kDiamond, kTriangleDown };
inline constexpr std::array<Marker, 5> kMarkers = {
    Marker::kCircle, Marker::kSquare, Marker::kTriangleUp, Marker::kDiamond, Marker::kTriangleDown};
// Legend entries: a swatch, then the name.
inline constexpr double kSwatchWidth = 22;
inline constexpr double kSwatchGap = 6;
inline constexpr double kLegendItemGap = 18;

inline void SetColour(cairo_t* cr, const Rgb& c) { cairo_set_source_rgb(cr, c.r, c.g, c.b); }

void SetFont(cairo_t* cr, double size, bool bold = false);

double TextWidth(cairo_t* cr, const std::string& text);

// Height of a line of text in the current font.
double LineHeight(cairo_t* cr);

enum class VAlign { kTop, kMiddle, kBottom };

// Draws `text` with its anchor at (x, y): halign 0 = left edge, 0.5 = centre, 1 = right edge;
// the vertical anchor is the font's line box, so labels in one row share a baseline.
void DrawText(cairo_t* cr, const std::string& text, double x, double y, double halign,
              VAlign valign);

}  // namespace sextant::plot
