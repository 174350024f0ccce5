//! PNG charts with plotters: lines with standard-error bands, scatter plots and bar charts.
//! Charts are drawn into memory and written atomically. The font (DejaVu Sans, in `assets/`)
//! is compiled in, so figures render the same on a machine without fonts.

use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};
use std::path::Path;
use std::sync::Once;

use crate::error::{Error, Result};
use crate::io::write_png;

const WIDTH: u32 = 800;
const HEIGHT: u32 = 520;

/// Colours for series, gates and tasks, in order (matplotlib's tab10).
pub const PALETTE: [RGBColor; 10] = [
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

/// The palette index of a method, the same in every figure: MT-LRP blue, LRP orange (LRP-2
/// brown), PCA green, raw pixels red, the true position purple, the random agent grey, and
/// Fig. 7's variants pink, olive and cyan.
pub fn method_colour(method: &str) -> usize {
    match method {
        "mtlrp" | "mtlrp-both" => 0,
        "lrp-2" => 5,
        "raw" => 3,
        "true-position" => 4,
        "mtlrp-none" => 6,
        "random" | "oracle" => 7,
        "mtlrp-consistency" => 8,
        "mtlrp-separation" => 9,
        m if m.starts_with("lrp-") => 1,
        m if m.starts_with("pca-") => 2,
        _ => 7,
    }
}

fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

fn init_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../assets/DejaVuSans.ttf");
        for style in [FontStyle::Normal, FontStyle::Bold, FontStyle::Italic, FontStyle::Oblique] {
            register_font("sans-serif", style, bytes).unwrap_or_else(|_| panic!("the bundled font is valid"));
        }
    });
}

/// One line of a line chart, with an optional ± band (e.g. the standard error) per point.
#[derive(Default)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    pub band: Option<Vec<f64>>,
    /// Its palette index (none: the series' position).
    pub colour: Option<usize>,
    /// Thin lines beside it, one per repetition, say.
    pub thin: Vec<Vec<(f64, f64)>>,
}

/// Axis labels and title, a note under the chart (what it leaves out, say), and where a line
/// chart's y axis starts.
pub struct Labels<'a> {
    pub title: &'a str,
    pub x: &'a str,
    pub y: &'a str,
    pub note: Option<&'a str>,
    /// The bottom of a line chart's y axis: values below it are drawn on it, marked ×.
    pub y_floor: Option<f64>,
    /// A line chart's legend in the lower right corner, rather than at the middle right (for
    /// curves that rise).
    pub legend_lower_right: bool,
}

impl<'a> Labels<'a> {
    /// Labels without a note.
    pub fn new(title: &'a str, x: &'a str, y: &'a str) -> Self {
        Self { title, x, y, note: None, y_floor: None, legend_lower_right: false }
    }
}

/// An axis tick's text: integers without a decimal point ("400", not "400.0"), other values
/// to four significant digits without trailing zeros ("2.1", not
/// "2.1000000000000001").
pub fn tick_label(v: f64) -> String {
    if !v.is_finite() {
        return v.to_string();
    }
    if v == v.round() && v.abs() < 1e15 {
        return format!("{}", v as i64);
    }
    let decimals = (3 - v.abs().log10().floor() as i32).clamp(0, 12) as usize;
    let text = format!("{v:.decimals$}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    if text == "-0" {
        "0".into()
    } else {
        text.into()
    }
}

fn tick(v: &f64) -> String {
    tick_label(*v)
}

/// Lines with this many points or fewer get a marker at each point, so that a line through a
/// few measured values shows where they are.
const MARKED_POINTS: usize = 25;

/// Writes `labels.note`, if any, in small type at the bottom left of `root`.
fn draw_note(
    root: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    labels: &Labels,
) -> std::result::Result<(), String> {
    if let Some(note) = labels.note {
        let (_, height) = root.dim_in_pixel();
        root.draw_text(note, &("sans-serif", 13).into_font().color(&BLACK.mix(0.7)), (12, height as i32 - 18))
            .map_err(e)?;
    }
    Ok(())
}

/// Draws `draw` into an in-memory bitmap of `size` and writes it to `path` as a PNG.
fn render(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(DrawingArea<BitMapBackend, plotters::coord::Shift>) -> std::result::Result<(), String>,
) -> Result<()> {
    init_fonts();
    let mut buffer = vec![0u8; (size.0 * size.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_error(path, e))?;
        draw(root.clone()).map_err(|message| Error::Write { path: path.to_path_buf(), message })?;
        root.present().map_err(|e| plot_error(path, e))?;
    }
    let img = image::RgbImage::from_raw(size.0, size.1, buffer).expect("buffer has the bitmap's size");
    write_png(path, &img)
}

/// Writes `img` below and right of a white margin of `left` × `top` pixels, with text labels
/// at pixel positions of the whole picture (e.g. row and column titles in the margin).
pub fn annotated_image(
    path: &Path,
    img: &image::RgbImage,
    (left, top): (u32, u32),
    labels: &[(String, (i32, i32))],
) -> Result<()> {
    render(path, (img.width() + left, img.height() + top), |root| {
        for (x, y, p) in img.enumerate_pixels() {
            root.draw_pixel(((x + left) as i32, (y + top) as i32), &RGBColor(p[0], p[1], p[2])).map_err(e)?;
        }
        let font = ("sans-serif", 14).into_font().color(&BLACK);
        for (text, at) in labels {
            root.draw_text(text, &font, *at).map_err(e)?;
        }
        Ok(())
    })
}

fn plot_error(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Write { path: path.to_path_buf(), message: e.to_string() }
}

fn e(err: impl std::fmt::Display) -> String {
    err.to_string()
}

/// The frame every chart shares: title, margins and room for the axis labels.
fn chart_builder<'a, 'b, DB: DrawingBackend>(
    root: &'a DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
) -> ChartBuilder<'a, 'b, DB> {
    let mut builder = ChartBuilder::on(root);
    builder.caption(title, ("sans-serif", 22)).margin(12).margin_bottom(24).x_label_area_size(40).y_label_area_size(60);
    builder
}

/// Range of values with a 5 % margin (and a unit range around a constant).
fn padded(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) =
        values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
    if !lo.is_finite() {
        return 0.0..1.0;
    }
    let pad = if hi > lo { 0.05 * (hi - lo) } else { 0.5 };
    lo - pad..hi + pad
}

/// Lines (with bands and thin lines) over a shared x axis. With `labels.y_floor`, the y axis
/// starts there and every value below it is drawn on the axis, its points marked ×.
pub fn line_chart(path: &Path, labels: &Labels, series: &[Series]) -> Result<()> {
    let floor = labels.y_floor.unwrap_or(f64::NEG_INFINITY);
    let clip = |(x, y): (f64, f64)| (x, y.max(floor));
    let xs = padded(series.iter().flat_map(|s| s.points.iter().map(|p| p.0)));
    let values = series.iter().flat_map(|s| {
        let thin = s.thin.iter().flatten().map(|p| p.1);
        s.points
            .iter()
            .enumerate()
            .flat_map(move |(i, p)| {
                let b = s.band.as_ref().map_or(0.0, |b| b[i]);
                [p.1 - b, p.1 + b]
            })
            .chain(thin)
    });
    let mut ys = padded(values.map(|v| v.max(floor)));
    if labels.y_floor.is_some() {
        ys.start = floor;
    }
    render(path, (WIDTH, HEIGHT), |root| {
        let mut chart = chart_builder(&root, labels.title).build_cartesian_2d(xs, ys).map_err(e)?;
        let mut mesh = chart.configure_mesh();
        mesh.x_desc(labels.x).y_desc(labels.y).x_label_formatter(&tick).y_label_formatter(&tick);
        mesh.draw().map_err(e)?;
        for (i, s) in series.iter().enumerate() {
            let c = colour(s.colour.unwrap_or(i));
            for line in &s.thin {
                chart
                    .draw_series(LineSeries::new(line.iter().map(|&p| clip(p)), c.mix(0.3).stroke_width(1)))
                    .map_err(e)?;
            }
            if let Some(band) = &s.band {
                let upper = s.points.iter().zip(band).map(|(p, b)| clip((p.0, p.1 + b)));
                let lower = s.points.iter().zip(band).rev().map(|(p, b)| clip((p.0, p.1 - b)));
                chart
                    .draw_series(std::iter::once(Polygon::new(upper.chain(lower).collect::<Vec<_>>(), c.mix(0.2))))
                    .map_err(e)?;
            }
            chart
                .draw_series(LineSeries::new(s.points.iter().map(|&p| clip(p)), c.stroke_width(2)))
                .map_err(e)?
                .label(&s.name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
            let shown = s.points.iter().filter(|p| p.1 >= floor);
            if s.points.len() <= MARKED_POINTS {
                chart.draw_series(shown.map(|&p| Circle::new(p, 3, c.filled()))).map_err(e)?;
            }
            let clipped = s.points.iter().filter(|p| p.1 < floor);
            chart.draw_series(clipped.map(|&p| Cross::new(clip(p), 5, c.stroke_width(2)))).map_err(e)?;
        }
        if series.len() > 1 || series.iter().any(|s| !s.name.is_empty()) {
            let corner = if labels.legend_lower_right {
                SeriesLabelPosition::LowerRight
            } else {
                SeriesLabelPosition::MiddleRight
            };
            chart
                .configure_series_labels()
                .position(corner)
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(e)?;
        }
        draw_note(&root, labels)
    })
}

/// A point of a scatter plot: position, colour index, marker index (0: circle, 1: cross,
/// 2: triangle, 3: square).
pub struct ScatterPoint {
    pub x: f64,
    pub y: f64,
    pub colour: usize,
    pub marker: usize,
}

/// A scatter plot with a legend of colours and of markers.
pub fn scatter(
    path: &Path,
    labels: &Labels,
    points: &[ScatterPoint],
    colour_names: &[String],
    marker_names: &[String],
) -> Result<()> {
    render(path, (WIDTH, WIDTH), |root| draw_scatter(&root, labels, points, colour_names, marker_names))
}

/// One panel of [`scatter_grid`]: its title and points.
pub struct Panel {
    pub title: String,
    pub points: Vec<ScatterPoint>,
}

/// Scatter plots side by side, up to three a row, each with its own axes and the same legend.
pub fn scatter_grid(
    path: &Path,
    (x, y): (&str, &str),
    panels: &[Panel],
    colour_names: &[String],
    marker_names: &[String],
) -> Result<()> {
    let cols = panels.len().clamp(1, 3);
    let rows = panels.len().div_ceil(cols).max(1);
    let side = 520;
    render(path, (cols as u32 * side, rows as u32 * side), |root| {
        for (area, panel) in root.split_evenly((rows, cols)).iter().zip(panels) {
            let labels = Labels::new(&panel.title, x, y);
            draw_scatter(area, &labels, &panel.points, colour_names, marker_names)?;
        }
        Ok(())
    })
}

fn draw_scatter(
    root: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    labels: &Labels,
    points: &[ScatterPoint],
    colour_names: &[String],
    marker_names: &[String],
) -> std::result::Result<(), String> {
    let xs = padded(points.iter().map(|p| p.x));
    let ys = padded(points.iter().map(|p| p.y));
    let mut chart = chart_builder(root, labels.title).build_cartesian_2d(xs, ys).map_err(e)?;
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(labels.x).y_desc(labels.y).x_label_formatter(&tick).y_label_formatter(&tick);
    mesh.draw().map_err(e)?;
    for p in points {
        let c = colour(p.colour).mix(0.6).filled();
        let at = (p.x, p.y);
        match p.marker % 4 {
            0 => chart.draw_series(std::iter::once(Circle::new(at, 3, c))),
            1 => chart.draw_series(std::iter::once(Cross::new(at, 3, colour(p.colour).stroke_width(1)))),
            2 => chart.draw_series(std::iter::once(TriangleMarker::new(at, 4, c))),
            _ => chart.draw_series(std::iter::once(Rectangle::new([at, at], c))),
        }
        .map_err(e)?;
    }
    // Legend entries for what this panel draws: colours as filled circles, markers in black.
    for (i, name) in colour_names.iter().enumerate().filter(|(i, _)| points.iter().any(|p| p.colour == *i)) {
        let c = colour(i);
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
            .map_err(e)?
            .label(name)
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, c.filled()));
    }
    for (i, name) in marker_names.iter().enumerate().filter(|(i, _)| points.iter().any(|p| p.marker == *i)) {
        chart.draw_series(std::iter::empty::<Circle<(f64, f64), i32>>()).map_err(e)?.label(name).legend(
            move |(x, y)| -> DynElement<BitMapBackend, (i32, i32)> {
                match i % 4 {
                    0 => Circle::new((x + 10, y), 4, BLACK.filled()).into_dyn(),
                    1 => Cross::new((x + 10, y), 4, BLACK).into_dyn(),
                    2 => TriangleMarker::new((x + 10, y), 5, BLACK.filled()).into_dyn(),
                    _ => Rectangle::new([(x + 6, y - 4), (x + 14, y + 4)], BLACK.filled()).into_dyn(),
                }
            },
        );
    }
    chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw().map_err(e)?;
    Ok(())
}

/// One group of a bar chart: a category (a method), its palette index, and its bars.
pub struct BarGroup {
    pub name: String,
    pub colour: usize,
    pub bars: Vec<Bar>,
}

/// A bar: a mean ± a whisker (the standard error), and the values it is the mean of, drawn
/// as dots.
pub struct Bar {
    pub mean: f64,
    pub whisker: f64,
    pub values: Vec<f64>,
}

/// Bars with ± whiskers and a dot per value, grouped per named category: the i-th bar of
/// every group is shaded alike, lightest first (say what each is in `labels.note`).
pub fn bar_chart(path: &Path, labels: &Labels, groups: &[BarGroup]) -> Result<()> {
    let bars = || groups.iter().flat_map(|g| &g.bars);
    let ys = padded(bars().flat_map(|b| {
        b.values.iter().copied().chain([b.mean - b.whisker, b.mean + b.whisker, 0.0]).collect::<Vec<_>>()
    }));
    let (y_low, n) = (ys.start, groups.len().max(1) as f64);
    render(path, (WIDTH, HEIGHT), |root| {
        let mut chart = chart_builder(&root, labels.title).build_cartesian_2d(0.0..n, ys).map_err(e)?;
        let none = |_: &f64| String::new();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_label_formatter(&none)
            .y_label_formatter(&tick)
            .y_desc(labels.y)
            .x_desc(labels.x)
            .draw()
            .map_err(e)?;
        let font = ("sans-serif", 15).into_font().color(&BLACK);
        for (i, group) in groups.iter().enumerate() {
            let k = group.bars.len().max(1) as f64;
            let width = 0.8 / k;
            for (j, bar) in group.bars.iter().enumerate() {
                let left = i as f64 + 0.1 + j as f64 * width;
                let centre = left + width / 2.0;
                let shade = 0.35 + 0.55 * (j as f64 + 1.0) / k;
                let body = Rectangle::new(
                    [(left + 0.02, 0.0), (left + width - 0.02, bar.mean)],
                    colour(group.colour).mix(shade).filled(),
                );
                chart.draw_series(std::iter::once(body)).map_err(e)?;
                let whisker = vec![(centre, bar.mean - bar.whisker), (centre, bar.mean + bar.whisker)];
                chart.draw_series(std::iter::once(PathElement::new(whisker, BLACK.stroke_width(2)))).map_err(e)?;
                chart
                    .draw_series(bar.values.iter().map(|&v| Circle::new((centre, v), 3, BLACK.mix(0.7).filled())))
                    .map_err(e)?;
            }
            let (x, y) = chart.backend_coord(&(i as f64 + 0.5, y_low));
            let (w, _) = root.estimate_text_size(&group.name, &font).map_err(e)?;
            root.draw_text(&group.name, &font, (x - w as i32 / 2, y + 6)).map_err(e)?;
        }
        draw_note(&root, labels)
    })
}

#[cfg(test)]
mod tests {
    use super::tick_label;

    #[test]
    fn ticks_print_integers_as_integers_and_round_the_rest() {
        let cases = [
            (400.0, "400"),
            (1.0, "1"),
            (0.0, "0"),
            (-85.0, "-85"),
            (8000.0, "8000"),
            (1.1 + 1.0, "2.1"), // 2.1000000000000001
            (0.25, "0.25"),
            (0.15000000596046448, "0.15"),
            (-0.0001, "-0.0001"),
            (1234.5678, "1235"),
            (0.012345, "0.01235"),
            (-1e-13, "0"),
        ];
        for (v, want) in cases {
            assert_eq!(tick_label(v), want, "{v}");
        }
    }
}
