//! One picture: the scene framed into the space between a title band and a legend, drawn,
//! captioned; and the finished RGB image.

use crate::camera::{Camera, Rect, View};
use crate::colour::Rgb;
use crate::font::{GLYPH_H, draw_text, text_width};
use crate::raster::{Canvas, Drawn};
use crate::scene::Scene;

/// Text colour on the light background.
const INK: Rgb = [20, 20, 20];
const TITLE_SCALE: i64 = 2;
const TEXT_SCALE: i64 = 1;
/// Gap around the drawing and between text lines (px).
const MARGIN: i64 = 10;
const LINE_GAP: i64 = 4;
const SWATCH: i64 = 9;

/// How a picture is laid out.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    pub width: u32,
    pub height: u32,
    pub background: Rgb,
    /// The first line, large, at the top.
    pub title: String,
    /// Smaller lines under the title (what is shown, numbers).
    pub captions: Vec<String>,
    /// Colour swatches with their meaning, at the bottom.
    pub legend: Vec<(Rgb, String)>,
}

impl Layout {
    pub fn new(width: u32, height: u32, title: impl Into<String>) -> Self {
        Self {
            width,
            height,
            background: [250, 250, 250],
            title: title.into(),
            captions: Vec::new(),
            legend: Vec::new(),
        }
    }

    pub fn caption(mut self, line: impl Into<String>) -> Self {
        self.captions.push(line.into());
        self
    }

    pub fn legend_entry(mut self, colour: Rgb, text: impl Into<String>) -> Self {
        self.legend.push((colour, text.into()));
        self
    }

    fn title_band(&self) -> i64 {
        let text_h = GLYPH_H * TEXT_SCALE + LINE_GAP;
        MARGIN + GLYPH_H * TITLE_SCALE + LINE_GAP + self.captions.len() as i64 * text_h
    }

    /// Legend entries go left to right, wrapping; returns each entry's top-left and the
    /// band's height.
    fn legend_places(&self) -> (Vec<(i64, i64)>, i64) {
        let row_h = SWATCH.max(GLYPH_H * TEXT_SCALE) + LINE_GAP;
        let (mut x, mut row) = (MARGIN, 0);
        let mut at = Vec::with_capacity(self.legend.len());
        for (_, text) in &self.legend {
            let w = SWATCH + 4 + text_width(text, TEXT_SCALE) + 3 * MARGIN / 2;
            if x > MARGIN && x + w > i64::from(self.width) - MARGIN {
                x = MARGIN;
                row += 1;
            }
            at.push((x, row));
            x += w;
        }
        let rows = if self.legend.is_empty() { 0 } else { row + 1 };
        let band = rows * row_h;
        let top = i64::from(self.height) - MARGIN - band;
        (
            at.into_iter().map(|(x, r)| (x, top + r * row_h)).collect(),
            band,
        )
    }

    /// Where the scene is fitted.
    pub fn drawing_rect(&self) -> Rect {
        let (_, legend) = self.legend_places();
        Rect {
            x0: MARGIN as f32,
            y0: (self.title_band() + MARGIN) as f32,
            x1: (i64::from(self.width) - MARGIN) as f32,
            y1: (i64::from(self.height) - MARGIN - legend - if legend > 0 { MARGIN } else { 0 })
                .max(self.title_band() + MARGIN + 1) as f32,
        }
    }
}

/// A finished picture: row-major RGB, 3 bytes a pixel.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
}

impl Image {
    pub fn pixel(&self, x: u32, y: u32) -> Option<Rgb> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = 3 * (y as usize * self.width as usize + x as usize);
        Some([self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]])
    }

    pub fn pixels(&self) -> impl Iterator<Item = Rgb> + '_ {
        self.rgb.chunks_exact(3).map(|c| [c[0], c[1], c[2]])
    }
}

/// Frames `scene` for `view` inside `layout`, draws it, adds title, captions and legend.
pub fn render(scene: &Scene, view: &View, layout: &Layout) -> (Image, Drawn) {
    let mut canvas = Canvas::new(layout.width.max(1), layout.height.max(1), layout.background);
    let camera = Camera::fit(view, scene.positions(), layout.drawing_rect());
    let drawn = canvas.draw(scene, &camera);
    // Text over a cleared band, so a point framed close to it cannot hide a letter.
    canvas.fill_rect(
        0,
        0,
        i64::from(canvas.width),
        layout.title_band(),
        layout.background,
    );
    draw_text(&mut canvas, MARGIN, MARGIN, &layout.title, TITLE_SCALE, INK);
    let mut y = MARGIN + GLYPH_H * TITLE_SCALE + LINE_GAP;
    for line in &layout.captions {
        draw_text(&mut canvas, MARGIN, y, line, TEXT_SCALE, INK);
        y += GLYPH_H * TEXT_SCALE + LINE_GAP;
    }
    let (places, _) = layout.legend_places();
    for ((colour, text), (x, y)) in layout.legend.iter().zip(places) {
        canvas.fill_rect(x - 1, y - 1, SWATCH + 2, SWATCH + 2, INK);
        canvas.fill_rect(x, y, SWATCH, SWATCH, *colour);
        draw_text(
            &mut canvas,
            x + SWATCH + 4,
            y + (SWATCH - GLYPH_H * TEXT_SCALE) / 2,
            text,
            TEXT_SCALE,
            INK,
        );
    }
    let rgb = canvas.pixels.iter().flatten().copied().collect();
    (
        Image {
            width: canvas.width,
            height: canvas.height,
            rgb,
        },
        drawn,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    #[test]
    fn the_scene_stays_between_title_and_legend() {
        let mut layout = Layout::new(320, 240, "Title").caption("one line");
        for k in 0..12 {
            layout = layout.legend_entry([200, 0, 0], format!("entry {k}"));
        }
        let r = layout.drawing_rect();
        let (places, band) = layout.legend_places();
        assert!(
            band > 0 && places.iter().any(|p| p.1 > places[0].1),
            "the legend wraps"
        );
        assert!(r.y0 as i64 >= layout.title_band() && (r.y1 as i64) <= 240 - band);
        let mut scene = Scene::new();
        scene.add_points(
            [
                (Point3::new(0.0, 0.0, 0.0), [0, 0, 255]),
                (Point3::new(1.0, 1.0, 1.0), [0, 0, 255]),
            ],
            2,
        );
        let (img, drawn) = render(&scene, &View::Iso, &layout);
        assert_eq!(
            (img.width, img.height, img.rgb.len()),
            (320, 240, 320 * 240 * 3)
        );
        assert_eq!(drawn.points, 2);
        assert_eq!(img.pixels().filter(|p| *p == [0, 0, 255]).count(), 8);
        assert!(img.pixels().any(|p| p == INK), "text is drawn");
    }
}
