//! Shared look of every figure: the font family and the line colours.

use plotters::style::RGBColor;

/// Font family of all text; the SVG backend writes it as `<text>`, so the viewer
/// picks the glyphs and no system font is needed at render time.
pub(crate) const FONT: &str = "sans-serif";

/// Distinct, colour-blind friendly colours (Tableau 10 without its red, which is
/// reserved for tolerance and difference lines).
pub(crate) const PALETTE: [RGBColor; 9] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];
/// Difference lines (target − response, force − drive).
pub(crate) const RED: RGBColor = RGBColor(214, 39, 40);
/// Tolerance lines.
pub(crate) const DARK_RED: RGBColor = RGBColor(160, 0, 0);
