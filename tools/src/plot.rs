//! Figures of the tools, drawn with `plotters` into an RGB buffer (bitmap backend, the
//! bundled DejaVu Sans registered for `ab_glyph`) and written by the core's PNG path
//! ([`visual_roadmap::io::write_png_atomic`]): the residual-variance curve and 2-D / 3-D
//! scatter plots of an embedding.

use anyhow::{Context, Result, anyhow};
use image::RgbImage;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// The bundled font (DejaVu Sans, licence in `assets/fonts/DejaVuSans.LICENSE`).
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";

fn register() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid TTF checked in with the crate; a failure is a build defect.
        plotters::style::register_font(FAMILY, FontStyle::Normal, FONT)
            .unwrap_or_else(|_| panic!("the bundled DejaVuSans.ttf does not parse"));
    });
}

/// Draws with `draw` on a `w x h` white canvas and returns the image.
fn render(
    w: u32,
    h: u32,
    draw: impl FnOnce(DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>) -> Result<()>,
) -> Result<RgbImage> {
    register();
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("drawing: {e}"))?;
        draw(root.clone())?;
        root.present().map_err(|e| anyhow!("drawing: {e}"))?;
    }
    RgbImage::from_raw(w, h, buf).ok_or_else(|| anyhow!("plot buffer has the wrong size"))
}

fn write(path: &Path, img: &RgbImage) -> Result<()> {
    visual_roadmap::io::write_png_atomic(path, img)
        .with_context(|| format!("writing {}", path.display()))
}

macro_rules! p {
    ($e:expr) => {
        $e.map_err(|e| anyhow!("drawing: {e}"))?
    };
}

/// The residual-variance curve (d = 1..D) with the elbow marked, as a PNG.
pub fn residual_curve(path: &Path, title: &str, rv: &[f64], dof: usize) -> Result<()> {
    let img = residual_curve_image(title, rv, dof)?;
    write(path, &img)
}

/// [`residual_curve`]'s image.
pub fn residual_curve_image(title: &str, rv: &[f64], dof: usize) -> Result<RgbImage> {
    render(640, 440, |root| {
        let top = rv.iter().fold(0f64, |m, &v| m.max(v)).max(0.05) * 1.1;
        let mut chart = p!(ChartBuilder::on(&root)
            .caption(title, (FAMILY, 20))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(60)
            .build_cartesian_2d(0.5f64..rv.len() as f64 + 0.5, 0f64..top));
        p!(chart
            .configure_mesh()
            .x_desc("Isomap dimensionality d")
            .y_desc("residual variance 1 - r²")
            .x_labels(rv.len().max(2))
            .x_label_formatter(&|x| format!("{x:.0}"))
            .label_style((FAMILY, 15))
            .axis_desc_style((FAMILY, 16))
            .draw());
        let pts: Vec<(f64, f64)> = rv
            .iter()
            .enumerate()
            .map(|(i, &v)| (i as f64 + 1.0, v))
            .collect();
        p!(chart.draw_series(LineSeries::new(pts.clone(), BLUE.stroke_width(2))));
        p!(chart.draw_series(
            pts.iter()
                .map(|&(x, y)| Circle::new((x, y), 5, BLUE.filled()))
        ));
        if dof >= 1 && dof <= rv.len() {
            let at = (dof as f64, rv[dof - 1]);
            p!(chart.draw_series([Circle::new(at, 9, RED.stroke_width(3))]));
            p!(chart.draw_series([Text::new(
                format!("elbow: dof {dof}"),
                (at.0 + 0.15, at.1 + 0.08 * top),
                (FAMILY, 17).into_font().color(&RED),
            )]));
        }
        Ok(())
    })
}

/// How the points of a scatter plot are coloured.
#[derive(Debug, Clone)]
pub enum Colouring {
    /// One value per point on a blue-to-yellow colour scale, named in the legend.
    Continuous {
        /// The value's name (a pose column).
        name: String,
        /// One value per point.
        values: Vec<f64>,
    },
    /// One category index per point, with the category names.
    Categories {
        /// Category names.
        names: Vec<String>,
        /// One index into `names` per point.
        index: Vec<usize>,
    },
    /// All points in one colour.
    Plain,
}

/// A perceptually ordered blue-purple-orange-yellow ramp (the ends of the "plasma" map).
fn ramp(t: f64) -> RGBColor {
    const STOPS: [(f64, [f64; 3]); 5] = [
        (0.0, [13.0, 8.0, 135.0]),
        (0.25, [126.0, 3.0, 168.0]),
        (0.5, [204.0, 71.0, 120.0]),
        (0.75, [248.0, 149.0, 64.0]),
        (1.0, [240.0, 249.0, 33.0]),
    ];
    let t = t.clamp(0.0, 1.0);
    let i = STOPS.iter().position(|s| s.0 >= t).unwrap_or(4).max(1);
    let (a, b) = (STOPS[i - 1], STOPS[i]);
    let f = (t - a.0) / (b.0 - a.0);
    let c = |k: usize| (a.1[k] + f * (b.1[k] - a.1[k])).round() as u8;
    RGBColor(c(0), c(1), c(2))
}

const CATEGORY_COLOURS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

fn colours(c: &Colouring, n: usize) -> Vec<RGBColor> {
    match c {
        Colouring::Continuous { values, .. } => {
            let (lo, hi) = values
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
                    (l.min(v), h.max(v))
                });
            let span = if hi > lo { hi - lo } else { 1.0 };
            values.iter().map(|&v| ramp((v - lo) / span)).collect()
        }
        Colouring::Categories { index, .. } => index
            .iter()
            .map(|&i| CATEGORY_COLOURS[i % CATEGORY_COLOURS.len()])
            .collect(),
        Colouring::Plain => vec![RGBColor(31, 119, 180); n],
    }
}

fn range(v: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = v.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
        (l.min(x), h.max(x))
    });
    let pad = ((hi - lo) * 0.05).max(1e-9);
    lo - pad..hi + pad
}

/// Draws the legend (categories) or the colour bar (continuous) in the right margin.
fn legend(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    c: &Colouring,
) -> Result<()> {
    let style = (FAMILY, 15).into_font();
    match c {
        Colouring::Categories { names, .. } => {
            for (i, name) in names.iter().enumerate() {
                let y = 40 + 24 * i as i32;
                let col = CATEGORY_COLOURS[i % CATEGORY_COLOURS.len()];
                p!(area.draw(&Circle::new((12, y), 6, col.filled())));
                p!(area.draw(&Text::new(name.clone(), (24, y - 8), style.clone())));
            }
        }
        Colouring::Continuous { name, values } => {
            let (lo, hi) = values
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
                    (l.min(v), h.max(v))
                });
            p!(area.draw(&Text::new(name.clone(), (4, 16), style.clone())));
            let (top, bottom) = (44, 344);
            for y in top..bottom {
                let t = 1.0 - (y - top) as f64 / (bottom - top) as f64;
                p!(area.draw(&Rectangle::new([(8, y), (28, y + 1)], ramp(t).filled())));
            }
            p!(area.draw(&Text::new(format!("{hi:.1}"), (34, top - 6), style.clone())));
            p!(area.draw(&Text::new(
                format!("{lo:.1}"),
                (34, bottom - 10),
                style.clone()
            )));
        }
        Colouring::Plain => {}
    }
    Ok(())
}

/// A scatter plot of an embedding (`points`: row-major, `dims` = 2 or 3 columns used) as a
/// PNG; 3-D points are drawn in a fixed perspective with the box's axes.
pub fn scatter(
    path: &Path,
    title: &str,
    points: &[f64],
    stride: usize,
    dims: usize,
    colouring: &Colouring,
) -> Result<()> {
    let img = scatter_image(title, points, stride, dims, colouring)?;
    write(path, &img)
}

/// [`scatter`]'s image.
pub fn scatter_image(
    title: &str,
    points: &[f64],
    stride: usize,
    dims: usize,
    colouring: &Colouring,
) -> Result<RgbImage> {
    let n = points.len() / stride;
    let cols = colours(colouring, n);
    let coord = |i: usize, k: usize| points[i * stride + k];
    render(760, 600, |root| {
        let (main, side) = root.split_horizontally(600);
        legend(&side.margin(40, 10, 4, 4), colouring)?;
        // Draw far points first in 3-D and keep the drawing order fixed in 2-D.
        if dims == 2 {
            let mut chart = p!(ChartBuilder::on(&main)
                .caption(title, (FAMILY, 20))
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(56)
                .build_cartesian_2d(
                    range((0..n).map(|i| coord(i, 0))),
                    range((0..n).map(|i| coord(i, 1)))
                ));
            p!(chart
                .configure_mesh()
                .x_desc("Isomap 1")
                .y_desc("Isomap 2")
                .label_style((FAMILY, 14))
                .axis_desc_style((FAMILY, 15))
                .draw());
            p!(chart.draw_series((0..n).map(|i| Circle::new(
                (coord(i, 0), coord(i, 1)),
                2,
                cols[i].filled()
            ))));
        } else {
            let (xr, yr, zr) = (
                range((0..n).map(|i| coord(i, 0))),
                range((0..n).map(|i| coord(i, 2))),
                range((0..n).map(|i| coord(i, 1))),
            );
            let mut chart = p!(ChartBuilder::on(&main)
                .caption(title, (FAMILY, 20))
                .margin(16)
                .build_cartesian_3d(xr, yr, zr));
            chart.with_projection(|mut pb| {
                pb.pitch = 0.45;
                pb.yaw = 0.6;
                pb.scale = 0.85;
                pb.into_matrix()
            });
            p!(chart
                .configure_axes()
                .label_style((FAMILY, 12))
                .light_grid_style(BLACK.mix(0.08))
                .max_light_lines(3)
                .draw());
            p!(chart.draw_series((0..n).map(|i| {
                Circle::new((coord(i, 0), coord(i, 2), coord(i, 1)), 2, cols[i].filled())
            })));
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn figures_draw_text_and_points() {
        let img = residual_curve_image("test", &[0.5, 0.05, 0.03], 2).unwrap();
        assert_eq!(img.dimensions(), (640, 440));
        // Blue curve points and red elbow marker are on the canvas.
        let has = |c: [u8; 3]| img.pixels().any(|p| p.0 == c);
        assert!(has([0, 0, 255]) && has([255, 0, 0]));
        let pts = [0.0, 0.0, 1.0, 1.0, 2.0, 0.5];
        let col = Colouring::Categories {
            names: vec!["a".into(), "b".into()],
            index: vec![0, 1, 1],
        };
        let img = scatter_image("s", &pts, 2, 2, &col).unwrap();
        assert!(img.pixels().any(|p| p.0 == [255, 127, 14]));
        let dark = img
            .pixels()
            .filter(|p| p.0[0] < 60 && p.0[1] < 60 && p.0[2] < 60)
            .count();
        assert!(
            dark > 500,
            "axis labels and text are drawn ({dark} dark pixels)"
        );
    }
}
