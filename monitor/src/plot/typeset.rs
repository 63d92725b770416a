//! Text of the figures, in PNG and SVG alike: a drawing-backend wrapper that
//! lays text out with each glyph's side bearing and the font's kerning
//! (plotters' own raster text drops the bearing, which opens gaps such as
//! "Constrain t"), and draws `_{…}` as a real subscript (smaller, lowered).

use std::error::Error;
use std::path::Path;

use ab_glyph::{Font, FontRef, GlyphId, PxScale, ScaleFont, point};
use plotters::prelude::{BitMapBackend, SVGBackend};
use plotters_backend::text_anchor::{HPos, Pos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind, FontFamily,
    FontStyle, FontTransform,
};

use super::style::FONT;

/// Subscript size, relative to the text's.
const SUB_SCALE: f64 = 0.7;
/// Subscript baseline drop, relative to the text's size.
const SUB_DROP: f64 = 0.2;
/// plotters' text box height, relative to the font size (and the SVG
/// backend's font-size divisor).
const BOX: f64 = 1.24;

/// Splits `text` into runs: (text, is a subscript); `_{…}` marks one.
#[must_use]
pub(crate) fn runs(text: &str) -> Vec<(&str, bool)> {
    let mut v = Vec::new();
    let mut rest = text;
    while let Some(k) = rest.find("_{") {
        let Some(end) = rest[k + 2..].find('}') else { break };
        if k > 0 {
            v.push((&rest[..k], false));
        }
        v.push((&rest[k + 2..k + 2 + end], true));
        rest = &rest[k + 3 + end..];
    }
    if !rest.is_empty() {
        v.push((rest, false));
    }
    v
}

/// A figure file: the backend it is drawn on.
pub(crate) trait Canvas {
    /// The backend's error.
    type Error: Error + Send + Sync + 'static;
    /// The backend.
    type Backend<'a>: DrawingBackend<ErrorType = Self::Error>
    where
        Self: 'a;
    /// The backend of a `size` [px] figure.
    fn open(&self, size: (u32, u32)) -> Self::Backend<'_>;
}

/// A PNG file.
pub(crate) struct Png<'p>(pub &'p Path);
/// An SVG file.
pub(crate) struct Svg<'p>(pub &'p Path);

impl Canvas for Png<'_> {
    type Error = <BitMapBackend<'static> as DrawingBackend>::ErrorType;
    type Backend<'a>
        = Typeset<BitMapBackend<'a>>
    where
        Self: 'a;
    fn open(&self, size: (u32, u32)) -> Self::Backend<'_> {
        Typeset { inner: BitMapBackend::new(self.0, size), vector: false }
    }
}

impl Canvas for Svg<'_> {
    type Error = std::io::Error;
    type Backend<'a>
        = Typeset<SVGBackend<'a>>
    where
        Self: 'a;
    fn open(&self, size: (u32, u32)) -> Self::Backend<'_> {
        Typeset { inner: SVGBackend::new(self.0, size), vector: true }
    }
}

/// The wrapper: everything but text goes to `inner` unchanged.
pub(crate) struct Typeset<DB> {
    inner: DB,
    /// Text is written as text (SVG), not rasterised.
    vector: bool,
}

fn font_error<E: Error + Send + Sync>(e: impl Error + Send + Sync + 'static) -> DrawingErrorKind<E> {
    DrawingErrorKind::FontError(Box::new(e))
}

/// The font's em [px] at plotters' font size `size`: the raster uses
/// PxScale(size) (ascent − descent = size); SVG writes font-size size/1.24.
fn em(font: &FontRef<'_>, size: f64, vector: bool) -> f64 {
    if vector {
        size / BOX
    } else {
        size * f64::from(font.units_per_em().unwrap_or(2048.0)) / f64::from(font.height_unscaled())
    }
}

/// Width [px] of one run at em `em`, kerning included.
fn width(font: &FontRef<'_>, text: &str, em: f64) -> f64 {
    let s = font.as_scaled(PxScale::from(
        (em * f64::from(font.height_unscaled()) / f64::from(font.units_per_em().unwrap_or(2048.0))) as f32,
    ));
    let mut prev: Option<GlyphId> = None;
    let mut w = 0.0_f32;
    for c in text.chars() {
        let id = s.glyph_id(c);
        if let Some(p) = prev {
            w += s.kern(p, id);
        }
        w += s.h_advance(id);
        prev = Some(id);
    }
    f64::from(w)
}

/// Each run with its size, x offset and baseline drop [px], and the total width.
fn layout<'t>(font: &FontRef<'_>, text: &'t str, size: f64, vector: bool) -> (Vec<(&'t str, f64, f64, f64)>, f64) {
    let mut x = 0.0;
    let mut out = Vec::new();
    for (t, sub) in runs(text) {
        let sz = if sub { size * SUB_SCALE } else { size };
        let drop = if sub { size * SUB_DROP } else { 0.0 };
        out.push((t, sz, x, drop));
        x += width(font, t, em(font, sz, vector));
    }
    (out, x)
}

/// A run's style: the text's, at another size and anchored at its left.
struct RunStyle<'s, S> {
    base: &'s S,
    size: f64,
    anchor: Pos,
}

impl<S: BackendTextStyle> BackendTextStyle for RunStyle<'_, S> {
    type FontError = S::FontError;
    fn color(&self) -> BackendColor {
        self.base.color()
    }
    fn size(&self) -> f64 {
        self.size
    }
    fn transform(&self) -> FontTransform {
        self.base.transform()
    }
    fn style(&self) -> FontStyle {
        self.base.style()
    }
    fn anchor(&self) -> Pos {
        self.anchor
    }
    fn family(&self) -> FontFamily<'_> {
        self.base.family()
    }
    fn layout_box(&self, text: &str) -> Result<((i32, i32), (i32, i32)), Self::FontError> {
        self.base.layout_box(text)
    }
    fn draw<E, F: FnMut(i32, i32, BackendColor) -> Result<(), E>>(
        &self,
        text: &str,
        pos: BackendCoord,
        draw: F,
    ) -> Result<Result<(), E>, Self::FontError> {
        self.base.draw(text, pos, draw)
    }
}

impl<DB: DrawingBackend> Typeset<DB> {
    /// Rasterises the runs glyph by glyph into the box coordinates, then
    /// anchors and rotates them like plotters does (baseline at size/2).
    fn raster<S: BackendTextStyle>(
        &mut self,
        font: &FontRef<'_>,
        text: &str,
        style: &S,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<DB::ErrorType>> {
        let size = style.size();
        let (runs, w) = layout(font, text, size, false);
        let (dx, dy) = offsets(style.anchor(), w, size / BOX);
        let trans = style.transform();
        let color = style.color();
        let (cw, ch) = self.inner.get_size();
        let mut pixels: Vec<(i32, i32, f32)> = Vec::new();
        for (t, sz, x0, drop) in runs {
            let scale = PxScale::from(sz as f32);
            let s = font.as_scaled(scale);
            let mut caret = x0 as f32;
            let base = (size / 2.0 + drop) as f32;
            let mut prev: Option<GlyphId> = None;
            for c in t.chars() {
                let id = s.glyph_id(c);
                if let Some(p) = prev {
                    caret += s.kern(p, id);
                }
                if let Some(o) = font.outline_glyph(id.with_scale_and_position(scale, point(caret, base))) {
                    let b = o.px_bounds();
                    o.draw(|x, y, cov| pixels.push((b.min.x as i32 + x as i32, b.min.y as i32 + y as i32, cov)));
                }
                caret += s.h_advance(id);
                prev = Some(id);
            }
        }
        for (x, y, cov) in pixels {
            let (x, y) = trans.transform(x + dx, y + dy);
            let (x, y) = (pos.0 + x, pos.1 + y);
            if x >= 0 && x < cw as i32 && y >= 0 && y < ch as i32 {
                let c = BackendColor { alpha: color.alpha * f64::from(cov.min(1.0)), rgb: color.rgb };
                self.inner.draw_pixel((x, y), c)?;
            }
        }
        Ok(())
    }

    /// SVG: one text element per run, each placed where the layout puts it.
    fn vector<S: BackendTextStyle>(
        &mut self,
        font: &FontRef<'_>,
        text: &str,
        style: &S,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<DB::ErrorType>> {
        let size = style.size();
        let (runs, w) = layout(font, text, size, true);
        let (dx, _) = offsets(style.anchor(), w, size / BOX);
        let trans = style.transform();
        // The SVG backend shifts each text element by a part of its own font
        // size (dy: 0.76 em from the top, ±0.5 ex from the centre or bottom):
        // a smaller run is shifted less, which is made up here.
        let k = match style.anchor().v_pos {
            VPos::Top => 0.76,
            VPos::Center => 0.27,
            VPos::Bottom => -0.27,
        };
        for (t, sz, x0, drop) in runs {
            let drop = drop + k * (size - sz) / BOX;
            let (x, y) = trans.transform(dx + x0.round() as i32, drop.round() as i32);
            let anchor = Pos::new(HPos::Left, style.anchor().v_pos);
            self.inner.draw_text(t, &RunStyle { base: style, size: sz, anchor }, (pos.0 + x, pos.1 + y))?;
        }
        Ok(())
    }
}

/// The box offsets of an anchor for a box of width × height [px].
fn offsets(anchor: Pos, width: f64, height: f64) -> (i32, i32) {
    let dx = match anchor.h_pos {
        HPos::Left => 0.0,
        HPos::Right => -width,
        HPos::Center => -width / 2.0,
    };
    let dy = match anchor.v_pos {
        VPos::Top => 0.0,
        VPos::Center => -height / 2.0,
        VPos::Bottom => -height,
    };
    (dx.round() as i32, dy.round() as i32)
}

impl<DB: DrawingBackend> DrawingBackend for Typeset<DB> {
    type ErrorType = DB::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.inner.get_size()
    }
    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.ensure_prepared()
    }
    fn present(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.present()
    }
    fn draw_pixel(&mut self, p: BackendCoord, c: BackendColor) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_pixel(p, c)
    }
    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_line(from, to, style)
    }
    fn draw_rect<S: BackendStyle>(
        &mut self,
        a: BackendCoord,
        b: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_rect(a, b, style, fill)
    }
    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_path(path, style)
    }
    fn draw_circle<S: BackendStyle>(
        &mut self,
        c: BackendCoord,
        r: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_circle(c, r, style, fill)
    }
    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.fill_polygon(vert, style)
    }
    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        size: (u32, u32),
        src: &[u8],
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.blit_bitmap(pos, size, src)
    }

    fn draw_text<S: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &S,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        if style.color().alpha == 0.0 {
            return Ok(());
        }
        let font = FontRef::try_from_slice(FONT).map_err(font_error)?;
        if !self.vector {
            self.raster(&font, text, style, pos)
        } else if runs(text).iter().any(|r| r.1) {
            self.vector(&font, text, style, pos)
        } else {
            self.inner.draw_text(text, style, pos)
        }
    }

    fn estimate_text_size<S: BackendTextStyle>(
        &self,
        text: &str,
        style: &S,
    ) -> Result<(u32, u32), DrawingErrorKind<Self::ErrorType>> {
        let font = FontRef::try_from_slice(FONT).map_err(font_error)?;
        let (_, w) = layout(&font, text, style.size(), self.vector);
        Ok((w.ceil() as u32, (style.size() / BOX) as u32))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subscripts_are_marked_runs() {
        assert_eq!(runs("c_{i}(t)"), [("c", false), ("i", true), ("(t)", false)]);
        assert_eq!(runs("d_{ij} [m]"), [("d", false), ("ij", true), (" [m]", false)]);
        assert_eq!(runs("plain_name"), [("plain_name", false)]);
        assert_eq!(runs("open_{"), [("open_{", false)]);
    }

    /// Renders `text` at 40 px, anchored left at x = 10, on a white PNG
    /// buffer, with this wrapper or with plotters' own text; the first and
    /// last inked columns.
    fn ink(text: &str, ours: bool) -> (usize, usize) {
        use plotters::prelude::*;
        let (w, h) = (400u32, 80u32);
        let mut buf = vec![255u8; (w * h * 3) as usize];
        super::super::style::register_font().expect("the font");
        let t = Text::new(text.to_string(), (10, 20), super::super::style::font(40));
        if ours {
            let root =
                Typeset { inner: BitMapBackend::with_buffer(&mut buf, (w, h)), vector: false }.into_drawing_area();
            root.draw(&t).and_then(|()| root.present()).expect("draws");
        } else {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            root.draw(&t).and_then(|()| root.present()).expect("draws");
        }
        let inked: Vec<bool> =
            (0..w as usize).map(|x| (0..h as usize).any(|y| buf[(y * w as usize + x) * 3] < 160)).collect();
        (inked.iter().position(|&i| i).unwrap_or(0), inked.iter().rposition(|&i| i).unwrap_or(0))
    }

    #[test]
    fn letters_keep_their_side_bearings() {
        let font = FontRef::try_from_slice(FONT).expect("the embedded font");
        let s = font.as_scaled(PxScale::from(40.0));
        for c in ['l', 'n', 'i', 'm'] {
            let lsb = s.h_side_bearing(s.glyph_id(c));
            assert!(lsb >= 2.0, "{c}: a visible bearing ({lsb} px)");
            let first = ink(&c.to_string(), true).0 as f32;
            assert!((first - (10.0 + lsb)).abs() <= 1.0, "{c}: ink at {first}, bearing puts it at {}", 10.0 + lsb);
            // plotters' own raster text starts the ink at the caret: the
            // missing bearing is the "Constrain t" gap.
            assert!(ink(&c.to_string(), false).0 as f32 <= 10.5, "{c}: plotters' text has changed");
        }
    }

    #[test]
    fn a_subscript_is_smaller_and_lower() {
        let font = FontRef::try_from_slice(FONT).expect("the embedded font");
        let (runs, w) = layout(&font, "c_{i}", 26.0, false);
        assert_eq!(runs.len(), 2);
        let (_, size, x, drop) = runs[1];
        assert!(size < 26.0 && drop > 0.0 && x > 0.0 && x < w, "{runs:?}");
        assert!(w < layout(&font, "ci", 26.0, false).1, "a subscript takes less room than the letter");
    }
}
