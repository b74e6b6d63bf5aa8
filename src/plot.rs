//! Figures: line charts of means with their intervals, one panel per quantity, drawn as SVG
//! with plotters. Every figure names its interval, ticks the x values its data have, keeps one
//! x range over its panels and one legend for all of them, and draws colours from
//! [`crate::palette`] (one per fleet, the same in every figure). Sizes are chosen for a figure
//! shrunk to a paper column (640 px wide, text at about 21 px: about 8 pt at 3.3 inches).

use crate::palette::Rgb;
use plotters::coord::types::RangedCoordf64;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

/// How a series' line is drawn (a second budget of the same module is dashed).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Dash {
    #[default]
    Solid,
    Dashed,
}

/// One line: points `(x, mean, low, high)`, the interval drawn as an error bar.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub label: String,
    pub color: Rgb,
    pub dash: Dash,
    pub points: Vec<(f64, f64, f64, f64)>,
}

impl Series {
    /// A solid line in the palette's colour for the fleet `name`, labelled with the name.
    pub fn fleet(name: &str, points: Vec<(f64, f64, f64, f64)>) -> Series {
        Series {
            label: name.to_string(),
            color: crate::palette::fleet(name),
            dash: Dash::Solid,
            points,
        }
    }
}

/// A reference value drawn across a panel as a thin line with its label.
#[derive(Debug, Clone, PartialEq)]
pub enum Mark {
    /// A vertical line at this x (a threshold on the x axis).
    X { at: f64, label: String },
    /// A horizontal line at this y (a reference fleet's value).
    Y { at: f64, label: String },
}

/// One panel of a figure: a quantity against the figure's x.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    pub title: String,
    /// The y axis title, with its unit.
    pub y_label: String,
    pub series: Vec<Series>,
    pub marks: Vec<Mark>,
}

/// A figure of panels stacked top to bottom, sharing an x axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    pub title: String,
    /// The x axis title, with its unit.
    pub x_label: String,
    /// A logarithmic x axis (team sizes, budgets).
    pub log_x: bool,
    /// Ticks at the data's x values (budgets, team sizes); otherwise at round numbers over the
    /// range (continuous x such as idle fractions).
    pub ticks_at_data: bool,
    /// What the points and error bars are, written under the title (for example "means over
    /// 20 training seeds; error bars: 95% bootstrap intervals").
    pub interval: String,
    pub panels: Vec<Panel>,
}

/// A figure could not be drawn.
#[derive(Debug, thiserror::Error)]
#[error("drawing the figure '{figure}': {message}")]
pub struct PlotError {
    pub figure: String,
    pub message: String,
}

const WIDTH: u32 = 640;
const PANEL_HEIGHT: u32 = 340;
// plotters writes a font of size s as s / 1.24 px: these are about 23 and 21 px in the SVG.
const TITLE_PX: u32 = 28;
const TEXT_PX: u32 = 26;
const LEGEND_ROW_PX: u32 = 30;
/// Bold grid lines only: faint, so the data stand out.
const GRID: RGBColor = RGBColor(225, 225, 225);

fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

/// The legend's entries: every distinct (label, colour, dash) over the panels, first seen first.
fn legend_entries(figure: &Figure) -> Vec<&Series> {
    let mut out: Vec<&Series> = Vec::new();
    for s in figure.panels.iter().flat_map(|p| &p.series) {
        if !out
            .iter()
            .any(|o| o.label == s.label && o.color == s.color && o.dash == s.dash)
        {
            out.push(s);
        }
    }
    out
}

/// Legend entries per row, from the longest label.
fn legend_columns(entries: &[&Series]) -> usize {
    let longest = entries
        .iter()
        .map(|s| s.label.chars().count())
        .max()
        .unwrap_or(1);
    let entry_px = 44 + longest as u32 * (TEXT_PX / 2) + 16;
    ((WIDTH - 16) / entry_px).max(1) as usize
}

/// Splits `text` into lines of at most `chars` characters at spaces.
fn wrap(text: &str, chars: usize) -> Vec<String> {
    let mut lines = vec![String::new()];
    for word in text.split_whitespace() {
        let line = lines.last_mut().expect("one line at least");
        if !line.is_empty() && line.chars().count() + 1 + word.chars().count() > chars {
            lines.push(word.to_string());
        } else {
            if !line.is_empty() {
                line.push(' ');
            }
            line.push_str(word);
        }
    }
    lines
}

/// The figure as an SVG document.
pub fn svg(figure: &Figure) -> Result<String, PlotError> {
    let mut text = String::new();
    let fail = |e: &dyn std::fmt::Display| PlotError {
        figure: figure.title.clone(),
        message: e.to_string(),
    };
    let chars = (WIDTH as usize - 16) * 2 / TEXT_PX as usize;
    let title = wrap(&figure.title, chars * TEXT_PX as usize / TITLE_PX as usize);
    let note = wrap(&figure.interval, chars);
    let entries = legend_entries(figure);
    let columns = legend_columns(&entries);
    let legend_rows = entries.len().div_ceil(columns) as u32;
    let head = 12
        + title.len() as u32 * (TITLE_PX + 6)
        + note.len() as u32 * (TEXT_PX + 4)
        + 8
        + legend_rows * LEGEND_ROW_PX
        + 8;
    let panels = figure.panels.len().max(1) as u32;
    let height = head + PANEL_HEIGHT * panels;
    let x_range = x_range(figure);
    let x_ticks = x_ticks(figure);
    {
        let root = SVGBackend::with_string(&mut text, (WIDTH, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(&e))?;
        let mut y = 12;
        for line in &title {
            root.draw(&Text::new(
                line.clone(),
                (8, y),
                ("sans-serif", TITLE_PX).into_font().style(FontStyle::Bold),
            ))
            .map_err(|e| fail(&e))?;
            y += (TITLE_PX + 6) as i32;
        }
        for line in &note {
            root.draw(&Text::new(
                line.clone(),
                (8, y),
                ("sans-serif", TEXT_PX).into_font(),
            ))
            .map_err(|e| fail(&e))?;
            y += (TEXT_PX + 4) as i32;
        }
        y += 8;
        let column_px = (WIDTH as i32 - 16) / columns as i32;
        for (k, s) in entries.iter().enumerate() {
            let x = 8 + column_px * (k % columns) as i32;
            let row_y = y + LEGEND_ROW_PX as i32 * (k / columns) as i32 + 10;
            let style = rgb(s.color).stroke_width(3);
            let swatch = [(x, row_y), (x + 34, row_y)];
            match s.dash {
                Dash::Solid => root.draw(&PathElement::new(swatch, style)),
                Dash::Dashed => root.draw(&DashedPathElement::new(swatch, 7, 4, style)),
            }
            .map_err(|e| fail(&e))?;
            root.draw(&Text::new(
                s.label.clone(),
                (x + 42, row_y - TEXT_PX as i32 / 2),
                ("sans-serif", TEXT_PX).into_font(),
            ))
            .map_err(|e| fail(&e))?;
        }
        let (_, body) = root.split_vertically(head);
        for (panel, area) in figure
            .panels
            .iter()
            .zip(body.split_evenly((figure.panels.len().max(1), 1)))
        {
            draw_panel(figure, panel, &area, x_range, &x_ticks).map_err(|e| fail(&e))?;
        }
        root.present().map_err(|e| fail(&e))?;
    }
    Ok(text)
}

type Area<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;

/// The x ticks: the data's x values, or round numbers over the range.
fn x_ticks(figure: &Figure) -> Vec<f64> {
    let xs = data_xs(figure);
    if figure.ticks_at_data {
        return xs;
    }
    match (xs.first(), xs.last()) {
        (Some(&a), Some(&b)) if figure.log_x && a > 0.0 => decade_ticks(a, b),
        (Some(_), Some(_)) => {
            let (a, b) = x_range(figure);
            round_ticks(a, b)
        }
        _ => Vec::new(),
    }
}

/// Powers of ten within `[a / 1.25, b * 1.25]`, with their doubles and fives when fewer than
/// three powers fall there.
fn decade_ticks(a: f64, b: f64) -> Vec<f64> {
    let (lo, hi) = (a / 1.25, b * 1.25);
    let decades = (lo.log10().floor() as i32)..=(hi.log10().ceil() as i32);
    let powers: Vec<f64> = decades
        .clone()
        .map(|k| 10f64.powi(k))
        .filter(|x| (lo..=hi).contains(x))
        .collect();
    if powers.len() >= 3 {
        return powers;
    }
    decades
        .flat_map(|k| [1.0, 2.0, 5.0].map(|m| m * 10f64.powi(k)))
        .filter(|x| (lo..=hi).contains(x))
        .collect()
}

/// Multiples of 1, 2 or 5 times a power of ten covering `[a, b]`, at most eight of them.
fn round_ticks(a: f64, b: f64) -> Vec<f64> {
    let span = (b - a).max(1e-9);
    let base = 10f64.powf((span / 8.0).log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * base)
        .find(|s| span / s <= 8.0)
        .unwrap_or(10.0 * base);
    let first = (a / step).ceil() as i64;
    let last = (b / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// The x values of the data over every panel, sorted and distinct.
fn data_xs(figure: &Figure) -> Vec<f64> {
    let mut xs: Vec<f64> = figure
        .panels
        .iter()
        .flat_map(|p| p.series.iter().flat_map(|s| s.points.iter().map(|q| q.0)))
        .chain(figure.panels.iter().flat_map(|p| {
            p.marks.iter().filter_map(|m| match m {
                Mark::X { at, .. } => Some(*at),
                Mark::Y { .. } => None,
            })
        }))
        .filter(|x| x.is_finite())
        .collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup_by(|a, b| (*a - *b).abs() <= 1e-9 * b.abs().max(1.0));
    xs
}

/// One x range for every panel, with a margin.
fn x_range(figure: &Figure) -> (f64, f64) {
    let xs = data_xs(figure);
    let (x0, x1) = match (xs.first(), xs.last()) {
        (Some(&a), Some(&b)) => (a, b),
        _ => (1.0, 2.0),
    };
    if figure.log_x && x0 > 0.0 {
        (x0 / 1.25, x1 * 1.25)
    } else {
        let span = ((x1 - x0) * 0.05).max(1e-6);
        (x0 - span, x1 + span)
    }
}

/// Series `k` of `n` is shifted a little along x so that error bars at the same x do not hide
/// each other (a proportion of the value on a log axis, of the range on a linear one).
fn dodge(figure: &Figure, range: (f64, f64), k: usize, n: usize, x: f64) -> f64 {
    let offset = k as f64 - (n as f64 - 1.0) / 2.0;
    if figure.log_x {
        x * (1.0 + 0.012 * offset)
    } else {
        x + (range.1 - range.0) * 0.004 * offset
    }
}

/// Too many or too dense ticks to label every one: keep every second (always the first and
/// the last) until at most twelve are left.
fn thin(ticks: &[f64]) -> Vec<f64> {
    let mut kept = ticks.to_vec();
    while kept.len() > 12 {
        let last = *kept.last().expect("non-empty");
        kept = kept.iter().copied().step_by(2).collect();
        if kept.last() != Some(&last) {
            kept.push(last);
        }
    }
    kept
}

/// A panel's y range: every point's interval and every horizontal mark, with a margin; from
/// zero to the value where all are one value, and [0, 1] where there is none.
fn y_range(panel: &Panel) -> (f64, f64) {
    let (mut y0, mut y1) = (f64::MAX, f64::MIN);
    for &(_, m, lo, hi) in panel.series.iter().flat_map(|s| s.points.iter()) {
        (y0, y1) = (y0.min(lo.min(m)), y1.max(hi.max(m)));
    }
    for mark in &panel.marks {
        if let Mark::Y { at, .. } = mark {
            (y0, y1) = (y0.min(*at), y1.max(*at));
        }
    }
    if y0 > y1 {
        (y0, y1) = (0.0, 1.0);
    }
    // One value alone (every point and mark alike): the axis from zero to it.
    if y1 - y0 < 1e-9 * y1.abs().max(1.0) {
        (y0, y1) = (y0.min(0.0), y1.max(0.0));
        if y1 - y0 < 1e-9 {
            y1 = y0 + 1.0;
        }
    }
    let pad = ((y1 - y0) * 0.08).max(1e-6);
    (y0 - pad, y1 + pad)
}

fn draw_panel(
    figure: &Figure,
    panel: &Panel,
    area: &Area,
    x_range: (f64, f64),
    x_ticks: &[f64],
) -> Result<(), DrawingAreaErrorKind<std::io::Error>> {
    let (y0, y1) = y_range(panel);
    let mut builder = ChartBuilder::on(area);
    builder
        .caption(
            &panel.title,
            ("sans-serif", TEXT_PX).into_font().style(FontStyle::Bold),
        )
        .margin(10)
        .margin_right(24)
        .x_label_area_size(60)
        .y_label_area_size(104);
    let ticks = thin(x_ticks);
    let (x0, x1) = x_range;
    if figure.log_x && x0 > 0.0 {
        let inner: LogCoord<f64> = (x0..x1).log_scale().into();
        let chart = builder.build_cartesian_2d(Ticked { inner, ticks }, y0..y1)?;
        draw_chart(chart, figure, panel, x_range)
    } else {
        let inner: RangedCoordf64 = (x0..x1).into();
        let chart = builder.build_cartesian_2d(Ticked { inner, ticks }, y0..y1)?;
        draw_chart(chart, figure, panel, x_range)
    }
}

/// An x axis whose ticks are given (and that has no minor grid).
struct Ticked<R> {
    inner: R,
    ticks: Vec<f64>,
}

impl<R: Ranged<ValueType = f64>> Ranged for Ticked<R> {
    type ValueType = f64;
    type FormatOption = plotters::coord::ranged1d::DefaultFormatting;

    fn range(&self) -> std::ops::Range<f64> {
        self.inner.range()
    }

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        self.inner.map(value, limit)
    }

    fn key_points<H: plotters::coord::ranged1d::KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.ticks.clone()
        }
    }

    fn axis_pixel_range(&self, limit: (i32, i32)) -> std::ops::Range<i32> {
        self.inner.axis_pixel_range(limit)
    }
}

/// Whole numbers without decimals (team sizes, budgets), others with two.
fn tick(x: &f64) -> String {
    if (x - x.round()).abs() < 1e-9 {
        format!("{x:.0}")
    } else {
        format!("{x:.2}")
    }
}

/// The mesh with the figure's axis titles, the panel's marks, then its series.
fn draw_chart<'a, X>(
    mut chart: ChartContext<'a, SVGBackend<'a>, Cartesian2d<X, RangedCoordf64>>,
    figure: &Figure,
    panel: &Panel,
    x_range: (f64, f64),
) -> Result<(), DrawingAreaErrorKind<std::io::Error>>
where
    X: Ranged<ValueType = f64> + plotters::coord::ranged1d::ValueFormatter<f64>,
{
    chart
        .configure_mesh()
        .light_line_style(TRANSPARENT)
        .bold_line_style(GRID)
        .x_desc(&figure.x_label)
        .y_desc(&panel.y_label)
        .label_style(("sans-serif", TEXT_PX))
        .axis_desc_style(("sans-serif", TEXT_PX))
        .y_labels(6)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .draw()?;
    let (y0, y1) = (chart.y_range().start, chart.y_range().end);
    for mark in &panel.marks {
        match mark {
            Mark::X { at, label } => {
                let style = BLACK.stroke_width(1);
                chart.draw_series(DashedLineSeries::new([(*at, y0), (*at, y1)], 6, 4, style))?;
                chart.draw_series(std::iter::once(Text::new(
                    label.clone(),
                    (*at, y1 - (y1 - y0) * 0.04),
                    ("sans-serif", TEXT_PX).into_font(),
                )))?;
            }
            Mark::Y { at, label } => {
                let (x0, x1) = x_range;
                let style = BLACK.stroke_width(1);
                chart.draw_series(DashedLineSeries::new([(x0, *at), (x1, *at)], 6, 4, style))?;
                // Above the line, so the text does not cross it.
                chart.draw_series(std::iter::once(Text::new(
                    label.clone(),
                    (x0, *at + (y1 - y0) * 0.09),
                    ("sans-serif", TEXT_PX).into_font(),
                )))?;
            }
        }
    }
    let n = panel.series.len();
    for (k, series) in panel.series.iter().enumerate() {
        let color = rgb(series.color);
        let at = |x: f64| dodge(figure, x_range, k, n, x);
        let line: Vec<(f64, f64)> = series
            .points
            .iter()
            .map(|&(x, m, _, _)| (at(x), m))
            .collect();
        match series.dash {
            Dash::Solid => {
                chart.draw_series(LineSeries::new(line, color.stroke_width(2)))?;
            }
            Dash::Dashed => {
                chart.draw_series(DashedLineSeries::new(line, 8, 5, color.stroke_width(2)))?;
            }
        }
        chart.draw_series(
            series
                .points
                .iter()
                .map(|&(x, m, _, _)| Circle::new((at(x), m), 3, color.filled())),
        )?;
        // A point without spread (a distribution's step, a reference) has no error bar.
        chart.draw_series(
            series
                .points
                .iter()
                .filter(|&&(_, _, lo, hi)| hi > lo)
                .map(|&(x, m, lo, hi)| ErrorBar::new_vertical(at(x), lo, m, hi, color.filled(), 8)),
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panel_of_one_value_spans_zero_to_it() {
        let panel = |points: Vec<(f64, f64, f64, f64)>, marks: Vec<Mark>| Panel {
            title: "t".into(),
            y_label: "y".into(),
            series: vec![Series::fleet("shared", points)],
            marks,
        };
        let mark = |at| Mark::Y {
            at,
            label: "largest budget".into(),
        };
        // Only a mark at 320: 0 to 320, with the 8% margin.
        let (a, b) = y_range(&panel(vec![], vec![mark(320.0)]));
        assert!(
            (a + 25.6).abs() < 1e-9 && (b - 345.6).abs() < 1e-9,
            "{a} {b}"
        );
        // All zero: 0 to 1.
        let (a, b) = y_range(&panel(vec![(8.0, 0.0, 0.0, 0.0)], vec![]));
        assert!(
            (a + 0.08).abs() < 1e-9 && (b - 1.08).abs() < 1e-9,
            "{a} {b}"
        );
        // Values that differ keep their own range.
        let (a, b) = y_range(&panel(vec![(8.0, 40.0, 20.0, 80.0)], vec![mark(320.0)]));
        assert!(
            (a - (20.0 - 24.0)).abs() < 1e-9 && (b - 344.0).abs() < 1e-9,
            "{a} {b}"
        );
    }

    fn figure(log_x: bool, xs: &[f64]) -> Figure {
        Figure {
            title: "freeloaders against budget".into(),
            x_label: "training episodes".into(),
            log_x,
            ticks_at_data: true,
            interval: "error bars: 95% bootstrap intervals over 20 training seeds".into(),
            panels: vec![Panel {
                title: "freeloaders".into(),
                y_label: "robots".into(),
                series: ["shared", "coma"]
                    .iter()
                    .enumerate()
                    .map(|(k, m)| Series {
                        dash: if k == 1 { Dash::Dashed } else { Dash::Solid },
                        ..Series::fleet(m, xs.iter().map(|&x| (x, 0.4, 0.3, 0.5)).collect())
                    })
                    .collect(),
                marks: vec![Mark::X {
                    at: xs[0],
                    label: "threshold".into(),
                }],
            }],
        }
    }

    #[test]
    fn a_figure_has_its_titles_labels_interval_and_one_line_and_legend_entry_per_series() {
        let svg = svg(&figure(true, &[10.0, 40.0])).unwrap();
        for text in [
            "freeloaders against budget",
            "training episodes",
            "robots",
            "shared",
            "coma",
            "95% bootstrap intervals",
            "threshold",
        ] {
            assert!(svg.contains(text), "{text} missing");
        }
        let solid = format!(
            "stroke=\"{}\" stroke-width=\"3\"",
            crate::palette::hex(crate::palette::fleet("shared"))
        );
        assert_eq!(
            svg.matches(&solid).count(),
            1,
            "one legend entry for the series"
        );
        let shared = crate::palette::hex(crate::palette::fleet("shared"));
        let coma = crate::palette::hex(crate::palette::fleet("coma"));
        assert_ne!(shared, coma);
        for color in [&shared, &coma] {
            let line = format!("stroke=\"{color}\" stroke-width=\"2\"");
            let mark = format!("stroke=\"{color}\" stroke-width=\"3\"");
            assert!(svg.contains(&line), "a line in {color}");
            // A dashed swatch is drawn dash by dash.
            assert!(svg.contains(&mark), "a legend mark in {color}");
        }
    }

    /// The x tick labels: text elements whose content is a number, in drawing order.
    fn numeric_labels(svg: &str) -> Vec<String> {
        svg.split("</text>")
            .filter_map(|t| t.rsplit('>').next())
            .map(str::trim)
            .filter(|t| !t.is_empty() && t.parse::<f64>().is_ok())
            .map(String::from)
            .collect()
    }

    #[test]
    fn the_x_axis_ticks_the_data_and_nothing_else() {
        for log_x in [true, false] {
            let svg = svg(&figure(log_x, &[2.0, 8.0, 32.0, 128.0])).unwrap();
            let labels = numeric_labels(&svg);
            for x in ["2", "8", "32", "128"] {
                assert_eq!(
                    labels.iter().filter(|l| *l == x).count(),
                    1,
                    "log {log_x}: {x} once among {labels:?}"
                );
            }
            for not_data in ["10", "20", "100", "50"] {
                assert!(
                    !labels.iter().any(|l| l == not_data),
                    "log {log_x}: {not_data} in {labels:?}"
                );
            }
        }
    }

    #[test]
    fn many_ticks_are_thinned_keeping_both_ends() {
        let ticks: Vec<f64> = (1..=30).map(f64::from).collect();
        let kept = thin(&ticks);
        assert!(kept.len() <= 12, "{kept:?}");
        assert_eq!(kept.first(), Some(&1.0));
        assert_eq!(kept.last(), Some(&30.0));
    }

    #[test]
    fn continuous_axes_tick_round_numbers() {
        assert_eq!(
            round_ticks(0.0, 1.0).len(),
            6,
            "{:?}",
            round_ticks(0.0, 1.0)
        );
        let t = round_ticks(0.03, 0.97);
        assert!(
            t.iter()
                .all(|x| (x * 10.0 - (x * 10.0).round()).abs() < 1e-9),
            "{t:?}"
        );
    }

    #[test]
    fn long_titles_wrap_at_spaces() {
        let lines = wrap("one two three four five", 9);
        assert_eq!(lines, ["one two", "three", "four five"]);
    }
}
