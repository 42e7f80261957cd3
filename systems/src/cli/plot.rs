//! The bench's scaling plot: garment-frames/s against characters, log-log, one line a deformer,
//! the goal as a dashed line; tick labels in a 3×5 pixel digit font (the plot needs digits only).

use crate::crowd::DeformKind;
use deepcloth::Result;
use std::path::Path;

const DIGITS: [[u8; 5]; 10] = [
    [0b111, 0b101, 0b101, 0b101, 0b111],
    [0b010, 0b110, 0b010, 0b010, 0b111],
    [0b111, 0b001, 0b111, 0b100, 0b111],
    [0b111, 0b001, 0b111, 0b001, 0b111],
    [0b101, 0b101, 0b111, 0b001, 0b001],
    [0b111, 0b100, 0b111, 0b001, 0b111],
    [0b111, 0b100, 0b111, 0b101, 0b111],
    [0b111, 0b001, 0b010, 0b010, 0b010],
    [0b111, 0b101, 0b111, 0b101, 0b111],
    [0b111, 0b101, 0b111, 0b001, 0b111],
];

struct Image {
    w: usize,
    h: usize,
    rgb: Vec<u8>,
}

impl Image {
    fn put(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < self.w && (y as usize) < self.h {
            let i = (y as usize * self.w + x as usize) * 3;
            self.rgb[i..i + 3].copy_from_slice(&c);
        }
    }

    fn line(&mut self, (x0, y0): (f64, f64), (x1, y1): (f64, f64), c: [u8; 3], dash: bool) {
        let n = ((x1 - x0).abs().max((y1 - y0).abs()) as usize).max(1);
        for k in 0..=n {
            if dash && (k / 6) % 2 == 1 {
                continue;
            }
            let t = k as f64 / n as f64;
            let (x, y) = (x0 + (x1 - x0) * t, y0 + (y1 - y0) * t);
            for (dx, dy) in [(0, 0), (1, 0), (0, 1)] {
                self.put(x as i64 + dx, y as i64 + dy, c);
            }
        }
    }

    fn text(&mut self, x: i64, y: i64, s: &str, c: [u8; 3]) {
        let scale = 2;
        for (k, ch) in s.chars().enumerate() {
            let Some(d) = ch.to_digit(10) else { continue };
            for (row, bits) in DIGITS[d as usize].iter().enumerate() {
                for col in 0..3 {
                    if bits >> (2 - col) & 1 == 1 {
                        for sy in 0..scale {
                            for sx in 0..scale {
                                self.put(
                                    x + (k as i64 * 4 + col) * scale + sx,
                                    y + row as i64 * scale + sy,
                                    c,
                                );
                            }
                        }
                    }
                }
            }
        }
    }
}

/// The decades a log axis spans: from the smallest value (at least `floor`) rounded down to a
/// power of ten, to the largest (at least `start`) rounded up, one decade at the least.
fn decades(values: impl Iterator<Item = f64> + Clone, floor: f64, start: f64) -> (f64, f64) {
    let lo = values
        .clone()
        .fold(f64::MAX, f64::min)
        .max(floor)
        .log10()
        .floor();
    let hi = values.fold(start, f64::max).log10().ceil().max(lo + 1.0);
    (lo, hi)
}

impl Image {
    /// The left and bottom axes of a plot area with the given margins.
    fn axes(&mut self, left: f64, top: f64, right: f64, bottom: f64, ink: [u8; 3]) {
        let (w, h) = (self.w as f64, self.h as f64);
        self.line((left, top), (left, h - bottom), ink, false);
        self.line((left, h - bottom), (w - right, h - bottom), ink, false);
    }

    /// A polyline through `points` (already in pixels).
    fn polyline(&mut self, points: impl Iterator<Item = (f64, f64)>, colour: [u8; 3]) {
        let mut last = None;
        for p in points {
            if let Some(q) = last {
                self.line(q, p, colour, false);
            }
            last = Some(p);
        }
    }
}

/// Writes the plot: `series` of (characters, garment-frames/s) points a deformer, the `goal`
/// in garment-frames/s dashed.
pub fn scaling_plot(
    path: &Path,
    series: &[(DeformKind, Vec<(f64, f64)>)],
    goal: f64,
) -> Result<()> {
    let (w, h, left, bottom, top, right) = (640usize, 420usize, 70.0, 50.0, 20.0, 20.0);
    let mut img = Image {
        w,
        h,
        rgb: [255u8, 255, 255].repeat(w * h),
    };
    let all: Vec<(f64, f64)> = series.iter().flat_map(|s| s.1.iter().copied()).collect();
    let xmax = all
        .iter()
        .map(|p| p.0)
        .fold(2.0, f64::max)
        .log2()
        .ceil()
        .max(1.0);
    let (ymin, ymax) = decades(all.iter().map(|p| p.1).chain([goal]), 1e-3, 1.0);
    let px = |x: f64| left + x.max(1.0).log2() / xmax * (w as f64 - left - right);
    let py = |y: f64| {
        h as f64 - bottom - (y.max(1e-3).log10() - ymin) / (ymax - ymin) * (h as f64 - bottom - top)
    };
    let grey = [215, 215, 215];
    let ink = [40, 40, 40];
    for e in 0..=xmax as u32 {
        let x = px(2f64.powi(e as i32));
        img.line((x, top), (x, h as f64 - bottom), grey, false);
        if e % 2 == 0 || xmax <= 4.0 {
            let label = (1u64 << e).to_string();
            img.text(
                x as i64 - 4 * label.len() as i64,
                (h as f64 - bottom + 8.0) as i64,
                &label,
                ink,
            );
        }
    }
    for e in ymin as i32..=ymax as i32 {
        let y = py(10f64.powi(e));
        img.line((left, y), (w as f64 - right, y), grey, false);
        let label = if e >= 0 {
            10u64.pow(e as u32).to_string()
        } else {
            "0".into()
        };
        img.text(4, y as i64 - 5, &label, ink);
    }
    img.axes(left, top, right, bottom, ink);
    img.line(
        (left, py(goal)),
        (w as f64 - right, py(goal)),
        [200, 40, 40],
        true,
    );
    for (d, pts) in series {
        let colour = match d {
            DeformKind::Skin => [30, 90, 200],
            DeformKind::Sim => [230, 130, 20],
            DeformKind::Neural => [40, 170, 80],
        };
        let mut pts = pts.clone();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        img.polyline(pts.iter().map(|p| (px(p.0), py(p.1))), colour);
        for p in &pts {
            let (x, y) = (px(p.0) as i64, py(p.1) as i64);
            for dy in -3..=3 {
                for dx in -3..=3 {
                    img.put(x + dx, y + dy, colour);
                }
            }
        }
    }
    deepcloth::io::write_png_rgb(path, w as u32, h as u32, &img.rgb)
}

/// One curve of a loss plot.
pub struct LossSeries {
    /// Line colour.
    pub colour: [u8; 3],
    /// (step, loss) points.
    pub points: Vec<(f64, f64)>,
}

/// Writes a training run's loss curves: each series' (step, loss) points, log y,
/// linear x; grid lines at the powers of ten, labelled with their exponent's magnitude digits
/// (`1` for 10⁻¹, `2` for 10⁻², the loss being below one), and the last step at the right.
pub fn loss_plot(path: &Path, series: &[LossSeries]) -> Result<()> {
    let (w, h, left, bottom, top, right) = (640usize, 420usize, 40.0, 40.0, 20.0, 20.0);
    let mut img = Image {
        w,
        h,
        rgb: [255u8, 255, 255].repeat(w * h),
    };
    let all: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .filter(|p| p.1 > 0.0 && p.1.is_finite())
        .collect();
    if all.is_empty() {
        // Nothing logged yet (a run stopped before its first metrics line): a blank plot.
        return deepcloth::io::write_png_rgb(path, w as u32, h as u32, &img.rgb);
    }
    let xmax = all.iter().map(|p| p.0).fold(1.0, f64::max);
    let (ymin, ymax) = decades(all.iter().map(|p| p.1), 1e-6, 1e-6);
    let px = |x: f64| left + x / xmax * (w as f64 - left - right);
    let py = |y: f64| {
        h as f64 - bottom - (y.max(1e-6).log10() - ymin) / (ymax - ymin) * (h as f64 - bottom - top)
    };
    let (grey, ink) = ([215, 215, 215], [40, 40, 40]);
    for e in ymin as i32..=ymax as i32 {
        let y = py(10f64.powi(e));
        img.line((left, y), (w as f64 - right, y), grey, false);
        img.text(4, y as i64 - 5, &e.unsigned_abs().to_string(), ink);
    }
    for k in 0..=4 {
        let x = px(xmax * k as f64 / 4.0);
        img.line((x, top), (x, h as f64 - bottom), grey, false);
    }
    let label = (xmax as u64).to_string();
    img.text(
        (w as f64 - right) as i64 - 8 * label.len() as i64,
        (h as f64 - bottom + 8.0) as i64,
        &label,
        ink,
    );
    img.axes(left, top, right, bottom, ink);
    for s in series {
        img.polyline(s.points.iter().map(|p| (px(p.0), py(p.1))), s.colour);
    }
    deepcloth::io::write_png_rgb(path, w as u32, h as u32, &img.rgb)
}
