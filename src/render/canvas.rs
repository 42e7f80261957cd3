//! Canvas, orthographic view, triangle and dot drawing.

use glam::{Vec2, Vec3};

/// An orthographic front view: looks down -Z (the body faces +Z), +Y up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrthoView {
    /// World point at the canvas centre.
    pub centre: Vec3,
    /// Pixels per metre.
    pub scale: f32,
}

/// The background of contact sheets and their tiles.
pub const SHEET_BACKGROUND: [u8; 3] = [30, 30, 36];

/// An RGB canvas with a depth buffer.
#[derive(Debug, Clone)]
pub struct Canvas {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// RGB8 pixels, rows top to bottom.
    pub rgb: Vec<u8>,
    depth: Vec<f32>,
}

impl Canvas {
    /// A canvas filled with `background`.
    pub fn new(width: usize, height: usize, background: [u8; 3]) -> Self {
        Canvas {
            width,
            height,
            rgb: background.repeat(width * height),
            depth: vec![f32::NEG_INFINITY; width * height],
        }
    }

    fn project(&self, v: &OrthoView, p: Vec3) -> Vec3 {
        let q = (p - v.centre) * v.scale;
        Vec3::new(
            self.width as f32 * 0.5 + q.x,
            self.height as f32 * 0.5 - q.y,
            q.z,
        )
    }

    /// Draws a triangle mesh shaded by a fixed light, nearest surface wins.
    pub fn draw_mesh(
        &mut self,
        view: &OrthoView,
        positions: &[Vec3],
        triangles: &[[u32; 3]],
        colour: [u8; 3],
    ) {
        let light = Vec3::new(0.35, 0.5, 1.0).normalize();
        for t in triangles {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            let n = (b - a).cross(c - a).normalize_or_zero();
            let shade = 0.25 + 0.75 * n.dot(light).abs();
            let col = colour.map(|x| (x as f32 * shade).min(255.0) as u8);
            let [pa, pb, pc] = [a, b, c].map(|p| self.project(view, p));
            self.fill_triangle(pa, pb, pc, col);
        }
    }

    fn fill_triangle(&mut self, a: Vec3, b: Vec3, c: Vec3, col: [u8; 3]) {
        let (a2, b2, c2) = (a.truncate(), b.truncate(), c.truncate());
        let d = (b2 - a2).perp_dot(c2 - a2);
        if d.abs() < 1e-9 {
            return;
        }
        let lo = a2.min(b2).min(c2).floor().max(Vec2::ZERO);
        let hi = a2
            .max(b2)
            .max(c2)
            .ceil()
            .min(Vec2::new(self.width as f32 - 1.0, self.height as f32 - 1.0));
        if lo.x > hi.x || lo.y > hi.y {
            return;
        }
        for y in lo.y as usize..=hi.y as usize {
            for x in lo.x as usize..=hi.x as usize {
                let p = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let w1 = (p - a2).perp_dot(c2 - a2) / d;
                let w2 = (b2 - a2).perp_dot(p - a2) / d;
                let w0 = 1.0 - w1 - w2;
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                let z = a.z * w0 + b.z * w1 + c.z * w2;
                let i = y * self.width + x;
                if z > self.depth[i] {
                    self.depth[i] = z;
                    self.rgb[i * 3..i * 3 + 3].copy_from_slice(&col);
                }
            }
        }
    }

    /// Draws a dot on top of everything.
    pub fn draw_dot(&mut self, view: &OrthoView, p: Vec3, radius: f32, col: [u8; 3]) {
        let c = self.project(view, p);
        let r = radius.ceil() as i64;
        for dy in -r..=r {
            for dx in -r..=r {
                if (dx * dx + dy * dy) as f32 > radius * radius {
                    continue;
                }
                let (x, y) = (c.x as i64 + dx, c.y as i64 + dy);
                if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
                    let i = y as usize * self.width + x as usize;
                    self.rgb[i * 3..i * 3 + 3].copy_from_slice(&col);
                }
            }
        }
    }

    /// A contact sheet: `tiles` (all the size of the first) in rows of `cols`, left to right,
    /// top to bottom, on [`SHEET_BACKGROUND`].
    pub fn sheet(tiles: &[Canvas], cols: usize) -> Canvas {
        let (tw, th) = tiles.first().map_or((1, 1), |t| (t.width, t.height));
        let cols = cols.clamp(1, tiles.len().max(1));
        let rows = tiles.len().div_ceil(cols).max(1);
        let mut sheet = Canvas::new(tw * cols, th * rows, SHEET_BACKGROUND);
        for (k, tile) in tiles.iter().enumerate() {
            sheet.blit(tile, (k % cols) * tw, (k / cols) * th);
        }
        sheet
    }

    /// Copies `tile` into this canvas with its top-left corner at (x, y).
    pub fn blit(&mut self, tile: &Canvas, x: usize, y: usize) {
        for ty in 0..tile.height {
            let yy = y + ty;
            if yy >= self.height {
                break;
            }
            let w = tile.width.min(self.width.saturating_sub(x));
            let src = &tile.rgb[ty * tile.width * 3..(ty * tile.width + w) * 3];
            self.rgb[(yy * self.width + x) * 3..(yy * self.width + x + w) * 3].copy_from_slice(src);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sheet_lays_tiles_out_in_rows() {
        let tiles: Vec<Canvas> = (0..5u8).map(|k| Canvas::new(2, 3, [k, 0, 0])).collect();
        let s = Canvas::sheet(&tiles, 3);
        assert_eq!((s.width, s.height), (6, 6));
        let red = |x: usize, y: usize| s.rgb[(y * s.width + x) * 3];
        assert_eq!(
            [red(0, 0), red(2, 0), red(4, 0), red(0, 3), red(2, 3)],
            [0, 1, 2, 3, 4]
        );
        assert_eq!(s.rgb[(3 * s.width + 4) * 3..][..3], SHEET_BACKGROUND);
    }

    #[test]
    fn nearer_triangle_wins() {
        let mut c = Canvas::new(20, 20, [0, 0, 0]);
        let v = OrthoView {
            centre: Vec3::ZERO,
            scale: 10.0,
        };
        let far = [
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let near = far.map(|p| p + Vec3::Z * 0.5);
        c.draw_mesh(&v, &near, &[[0, 1, 2]], [0, 255, 0]);
        c.draw_mesh(&v, &far, &[[0, 1, 2]], [255, 0, 0]);
        let centre = (10 * 20 + 10) * 3;
        assert!(
            c.rgb[centre + 1] > 0 && c.rgb[centre] == 0,
            "the near (green) triangle is visible"
        );
    }
}
