//! PNG figures drawn with plotters: a 2-D track (East on x, North on y, equal scale), a grid
//! of time-series panels, and latency percentile curves on log–log axes. Text uses DejaVu Sans embedded in the binary (crate `dejavu`, through
//! plotters' `ab_glyph` feature), so no system fonts, fontconfig or freetype are needed.

use std::ops::Range;
use std::path::Path;
use std::sync::Once;

use anyhow::{anyhow, Context};
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

/// A drawing area of a PNG figure.
pub type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// A 2-D chart on a PNG figure, with axes `X` and `Y` (linear or logarithmic).
type Chart<'a, X, Y> = ChartContext<'a, BitMapBackend<'a>, Cartesian2d<X, Y>>;

/// One named curve: (x, y) points in data units.
pub struct Line<'a> {
    pub label: &'a str,
    pub points: Vec<(f64, f64)>,
}

/// One time-series panel: a title, the unit of its y axis, and its curves against time.
pub struct Panel<'a> {
    pub title: &'a str,
    pub y_label: &'a str,
    pub lines: Vec<Line<'a>>,
}

/// One series of a bar chart: a value per group, `None` where there is none.
pub struct Bars<'a> {
    pub label: &'a str,
    pub values: Vec<Option<f64>>,
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
];
const CAPTION: u32 = 20;
const MARGIN: u32 = 12;
const X_LABEL_AREA: u32 = 40;
const Y_LABEL_AREA: u32 = 70;

/// Draws a `size` (width, height) pixel PNG at `path`: white background, then `draw`.
pub fn png(path: &Path, size: (u32, u32), draw: impl FnOnce(&Area) -> anyhow::Result<()>) -> anyhow::Result<()> {
    static FONTS: Once = Once::new();
    FONTS.call_once(|| {
        let font = register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
        assert!(font.is_ok(), "the dejavu crate ships a valid TrueType font");
    });
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(plot_error)?;
    draw(&root.margin(10, 10, 10, 10))?;
    root.present().map_err(plot_error).with_context(|| format!("cannot write {}", path.display()))
}

/// A track in the horizontal plane: each line's points are (East, North) in metres, drawn
/// with one metre the same length on both axes.
pub fn track(area: &Area, title: &str, lines: &[Line]) -> anyhow::Result<()> {
    let (x, y) = (padded(lines, |p| p.0), padded(lines, |p| p.1));
    chart(area, title, ("East (m)", "North (m)"), |plot| equal_scale(x, y, plot), lines)
}

/// A 3-D track: the path's (East, North) waypoints at `path_height` and the vehicle's points
/// (East, height = −depth, North), in metres.
pub fn track3d(
    area: &Area,
    title: &str,
    path_en: &[(f64, f64)],
    vehicle: &[(f64, f64, f64)],
    path_height: f64,
) -> anyhow::Result<()> {
    let path: Vec<(f64, f64, f64)> = path_en.iter().map(|&(e, n)| (e, path_height, n)).collect();
    let all = || path.iter().chain(vehicle);
    let x = span(all().map(|p| p.0));
    let y = span(all().map(|p| p.1));
    let z = span(all().map(|p| p.2));
    let widen = |r: Range<f64>| r.start - 1.0..r.end + 1.0;
    let area = area.titled(title, ("sans-serif", CAPTION)).map_err(plot_error)?;
    let mut chart =
        ChartBuilder::on(&area).margin(MARGIN).build_cartesian_3d(widen(x), widen(y), widen(z)).map_err(plot_error)?;
    chart.with_projection(|mut p| {
        p.pitch = 0.5;
        p.yaw = 0.6;
        p.scale = 0.85;
        p.into_matrix()
    });
    chart
        .configure_axes()
        .label_style(("sans-serif", 14))
        .x_formatter(&|v| format!("E {v:.0}"))
        .y_formatter(&|v| format!("{v:.0} m"))
        .z_formatter(&|v| format!("N {v:.0}"))
        .draw()
        .map_err(plot_error)?;
    for (i, (label, points)) in [("path", &path), ("vehicle", &vehicle.to_vec())].into_iter().enumerate() {
        let color = COLORS[i];
        chart
            .draw_series(LineSeries::new(points.iter().copied(), color.stroke_width(2)))
            .map_err(plot_error)?
            .label(label)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(plot_error)?;
    Ok(())
}

/// `panels` in a grid of `cols` columns, each against time (s) on its x axis.
pub fn panels(area: &Area, panels: &[Panel], cols: usize) -> anyhow::Result<()> {
    let rows = panels.len().div_ceil(cols);
    for (cell, panel) in area.split_evenly((rows, cols)).iter().zip(panels) {
        let x = span(panel.lines.iter().flat_map(|l| &l.points).map(|p| p.0));
        let y = padded(&panel.lines, |p| p.1);
        chart(cell, panel.title, ("time (s)", panel.y_label), |_| (x, y), &panel.lines)?;
    }
    Ok(())
}

/// A line chart of `lines` against x, with the axes labelled `labels` (x, y).
pub fn xy(area: &Area, title: &str, labels: (&str, &str), lines: &[Line]) -> anyhow::Result<()> {
    let (x, y) = (padded(lines, |p| p.0), padded(lines, |p| p.1));
    chart(area, title, labels, |_| (x, y), lines)
}

/// A polar plot: each line's points are (direction in degrees from north toward east, radius),
/// north up, east right, with rings labelled in the radius's units. A line that goes more
/// than half way round is closed. The outer ring is `r_max` (so that panels side by side
/// share a scale).
pub fn polar(area: &Area, title: &str, lines: &[Line], r_max: f64) -> anyhow::Result<()> {
    let area = area.titled(title, ("sans-serif", 16)).map_err(plot_error)?;
    let r_max = if r_max > 0.0 && r_max.is_finite() { r_max * 1.05 } else { 1.0 };
    let (w, h) = area.dim_in_pixel();
    let side = w.min(h).saturating_sub(2 * MARGIN);
    let area = area.margin((h - side) / 2, (h - side) / 2, (w - side) / 2, (w - side) / 2);
    let edge = r_max * 1.18;
    let mut chart = ChartBuilder::on(&area).build_cartesian_2d(-edge..edge, -edge..edge).map_err(plot_error)?;
    let at = |deg: f64, r: f64| (r * deg.to_radians().sin(), r * deg.to_radians().cos());
    let grey = RGBColor(200, 200, 200);
    for k in 1..=4 {
        let r = r_max * f64::from(k) / 4.0;
        let ring: Vec<(f64, f64)> = (0..=120).map(|i| at(f64::from(i) * 3.0, r)).collect();
        chart.draw_series(LineSeries::new(ring, grey.stroke_width(1))).map_err(plot_error)?;
        let label = if r_max >= 100.0 { format!("{r:.3e}") } else { format!("{r:.2}") };
        chart
            .draw_series([Text::new(label, at(45.0, r), ("sans-serif", 12).into_font().color(&RGBColor(90, 90, 90)))])
            .map_err(plot_error)?;
    }
    for deg in (0..360).step_by(30) {
        let deg = f64::from(deg);
        chart.draw_series(LineSeries::new([(0.0, 0.0), at(deg, r_max)], grey.stroke_width(1))).map_err(plot_error)?;
        let (x, y) = at(deg, r_max * 1.1);
        chart
            .draw_series([Text::new(
                format!("{deg:.0}°"),
                (x - r_max * 0.05, y + r_max * 0.03),
                ("sans-serif", 13).into_font(),
            )])
            .map_err(plot_error)?;
    }
    for (i, line) in lines.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        let mut points: Vec<(f64, f64)> = line.points.iter().map(|&(d, r)| at(d, r)).collect();
        let (lo, hi) =
            line.points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.0), b.max(p.0)));
        if line.points.len() > 2 && hi - lo > 180.0 {
            points.push(points[0]);
        }
        chart
            .draw_series(LineSeries::new(points.clone(), color.stroke_width(2)))
            .map_err(plot_error)?
            .label(line.label)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2)));
        chart.draw_series(points.iter().map(|&p| Circle::new(p, 3, color.filled()))).map_err(plot_error)?;
    }
    legend(&mut chart, SeriesLabelPosition::UpperRight)
}

/// A grouped bar chart: the `groups` along x, in each one bar per series in the palette's
/// colours (a legend names them) with its value above it; `None` leaves its slot empty. The y
/// axis starts at zero.
pub fn bars(area: &Area, title: &str, y_label: &str, groups: &[&str], series: &[Bars]) -> anyhow::Result<()> {
    let area = area.titled(title, ("sans-serif", CAPTION)).map_err(plot_error)?;
    let top = series.iter().flat_map(|s| s.values.iter().flatten()).fold(0f64, |m, &v| m.max(v));
    let top = if top > 0.0 && top.is_finite() { top * 1.2 } else { 1.0 };
    let mut chart = ChartBuilder::on(&area)
        .margin(MARGIN)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(Groups(groups.len().max(1)), 0.0..top)
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_label_formatter(&|v| groups.get(v.floor() as usize).map_or(String::new(), |g| g.to_string()))
        .y_desc(y_label)
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16))
        .draw()
        .map_err(plot_error)?;
    let width = 0.8 / series.len().max(1) as f64;
    let text = |v: f64| if top >= 1000.0 { format!("{v:.2e}") } else { format!("{v:.2}") };
    for (i, s) in series.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        let slots = s.values.iter().enumerate().filter_map(|(g, v)| Some((g as f64 + 0.1 + i as f64 * width, (*v)?)));
        let slots: Vec<(f64, f64)> = slots.collect();
        chart
            .draw_series(slots.iter().map(|&(x, v)| Rectangle::new([(x, 0.0), (x + 0.9 * width, v)], color.filled())))
            .map_err(plot_error)?
            .label(s.label)
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], color.filled()));
        let label = |&(x, v): &(f64, f64)| Text::new(text(v), (x, v + top * 0.01), ("sans-serif", 11).into_font());
        chart.draw_series(slots.iter().map(label)).map_err(plot_error)?;
    }
    legend(&mut chart, SeriesLabelPosition::UpperLeft)
}

/// The x axis of a bar chart: `0` groups side by side, group g spanning g … g + 1, a tick at
/// the centre of each.
struct Groups(usize);

impl Ranged for Groups {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, (lo, hi): (i32, i32)) -> i32 {
        lo + (value / self.0 as f64 * f64::from(hi - lo)).round() as i32
    }

    fn key_points<H: KeyPointHint>(&self, _: H) -> Vec<f64> {
        (0..self.0).map(|g| g as f64 + 0.5).collect()
    }

    fn range(&self) -> Range<f64> {
        0.0..self.0 as f64
    }
}

/// A captioned line chart with labelled axes, a mesh, and a legend when there are several lines.
/// `ranges` gets the plotting area's (width, height) in pixels and returns the axis ranges.
fn chart(
    area: &Area,
    caption: &str,
    (x_label, y_label): (&str, &str),
    ranges: impl FnOnce((u32, u32)) -> (Range<f64>, Range<f64>),
    lines: &[Line],
) -> anyhow::Result<()> {
    let area = area.titled(caption, ("sans-serif", CAPTION)).map_err(plot_error)?;
    let (w, h) = area.dim_in_pixel();
    let (x, y) = ranges((w.saturating_sub(2 * MARGIN + Y_LABEL_AREA), h.saturating_sub(2 * MARGIN + X_LABEL_AREA)));
    let mut chart = ChartBuilder::on(&area)
        .margin(MARGIN)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(x, y)
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        // Six labels: a wide number such as an energy in J still fits between its neighbours.
        .x_labels(6)
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16))
        .draw()
        .map_err(plot_error)?;
    draw_lines(&mut chart, lines)?;
    if lines.len() > 1 {
        legend(&mut chart, SeriesLabelPosition::MiddleRight)?;
    }
    Ok(())
}

/// Latency percentile curves as HdrHistogram's plots draw them, on log–log axes: each line's
/// points are (1/(1−p), µs), the x axis labelled with the percentile p; `limit` (label, µs)
/// is drawn as a dashed horizontal line.
pub fn percentiles(area: &Area, title: &str, lines: &[Line], (limit_label, limit): (&str, f64)) -> anyhow::Result<()> {
    let points = || lines.iter().flat_map(|l| &l.points);
    let x = 1.0..span(points().map(|p| p.0)).end.max(100.0);
    let y = span(points().map(|p| p.1).chain([limit]));
    let area = area.titled(title, ("sans-serif", CAPTION)).map_err(plot_error)?;
    let mut chart = ChartBuilder::on(&area)
        .margin(MARGIN)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(x.clone().log_scale(), (y.start.max(0.1) / 2.0..y.end * 2.0).log_scale())
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .x_desc("percentile")
        .y_desc("latency (µs)")
        .x_label_formatter(&|v| percentile_label(*v))
        .y_label_formatter(&|v| if *v >= 1.0 { format!("{v:.0}") } else { format!("{v:.2}") })
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16))
        .draw()
        .map_err(plot_error)?;
    draw_lines(&mut chart, lines)?;
    chart
        .draw_series(DashedLineSeries::new([(x.start, limit), (x.end, limit)], 10, 6, BLACK.stroke_width(2)))
        .map_err(plot_error)?
        .label(limit_label)
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK.stroke_width(2)));
    legend(&mut chart, SeriesLabelPosition::LowerRight)
}

/// The percentile p of an x coordinate 1/(1−p), as "99.9%": as many decimals as the nines need.
fn percentile_label(x: f64) -> String {
    let decimals = (x.log10().floor() as usize).saturating_sub(1);
    let text = format!("{:.*}", decimals, 100.0 * (1.0 - 1.0 / x));
    let text = if text.contains('.') { text.trim_end_matches('0').trim_end_matches('.') } else { &text };
    format!("{text}%")
}

/// Draws `lines` in the palette's colours, each with a legend entry.
fn draw_lines<X, Y>(chart: &mut Chart<'_, X, Y>, lines: &[Line]) -> anyhow::Result<()>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    for (i, line) in lines.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        chart
            .draw_series(LineSeries::new(line.points.iter().copied(), color.stroke_width(2)))
            .map_err(plot_error)?
            .label(line.label)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    Ok(())
}

/// The legend of the labelled series drawn so far, at `position`.
fn legend<X, Y>(chart: &mut Chart<'_, X, Y>, position: SeriesLabelPosition) -> anyhow::Result<()>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(plot_error)
}

/// The range of one coordinate (`pick`) over all points, widened by 5 % on each side, or by
/// ±1 when the data are flat.
fn padded(lines: &[Line], pick: impl Fn(&(f64, f64)) -> f64) -> Range<f64> {
    let r = span(lines.iter().flat_map(|l| &l.points).map(pick));
    let pad = (r.end - r.start) * 0.05;
    if pad > 1e-9 {
        r.start - pad..r.end + pad
    } else {
        r.start - 1.0..r.end + 1.0
    }
}

/// min..max of `values` (0..0 when there are none).
fn span(values: impl Iterator<Item = f64>) -> Range<f64> {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if lo <= hi {
        lo..hi
    } else {
        0.0..0.0
    }
}

/// Widens the narrower of `x` and `y` about its centre so that both have the same data units
/// per pixel on a plot of `(w, h)` pixels.
fn equal_scale(x: Range<f64>, y: Range<f64>, (w, h): (u32, u32)) -> (Range<f64>, Range<f64>) {
    let (w, h) = (f64::from(w.max(1)), f64::from(h.max(1)));
    let per_px = ((x.end - x.start) / w).max((y.end - y.start) / h);
    let widen = |r: Range<f64>, px: f64| {
        let (mid, half) = ((r.start + r.end) / 2.0, per_px * px / 2.0);
        mid - half..mid + half
    };
    (widen(x, w), widen(y, h))
}

fn plot_error(e: impl std::fmt::Display) -> anyhow::Error {
    anyhow!("plotting failed: {e}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_scale_gives_both_axes_the_same_units_per_pixel() {
        let (x, y) = equal_scale(0.0..10.0, -1.0..1.0, (200, 100));
        assert_eq!(x, 0.0..10.0);
        assert_eq!(y, -2.5..2.5);
        let (x, y) = equal_scale(0.0..1.0, 0.0..30.0, (100, 300));
        assert_eq!((x, y), (-4.5..5.5, 0.0..30.0));
    }

    #[test]
    fn percentile_labels_show_the_nines() {
        let labels: Vec<String> = [1.0, 2.0, 10.0, 20.0, 100.0, 200.0, 1e3, 1e4].map(percentile_label).into();
        assert_eq!(labels, ["0%", "50%", "90%", "95%", "99%", "99.5%", "99.9%", "99.99%"]);
    }

    #[test]
    fn flat_data_get_a_visible_range() {
        let lines = [Line { label: "z", points: vec![(0.0, 3.0), (1.0, 3.0)] }];
        assert_eq!(padded(&lines, |p| p.1), 2.0..4.0);
        assert_eq!(padded(&lines, |p| p.0), -0.05..1.05);
    }
}
