//! Figures: line charts of means with their intervals, one panel per quantity, drawn as SVG
//! with plotters (axis titles with units, a legend per panel).

use plotters::prelude::*;

/// One line: points `(x, mean, low, high)`, the interval drawn as an error bar.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64, f64, f64)>,
}

/// One panel of a figure: a quantity against the figure's x.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    pub title: String,
    /// The y axis title, with its unit.
    pub y_label: String,
    pub series: Vec<Series>,
}

/// A figure of panels stacked top to bottom, sharing an x axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    pub title: String,
    /// The x axis title, with its unit.
    pub x_label: String,
    /// A logarithmic x axis (team sizes, budgets).
    pub log_x: bool,
    pub panels: Vec<Panel>,
}

/// A figure could not be drawn.
#[derive(Debug, thiserror::Error)]
#[error("drawing the figure '{figure}': {message}")]
pub struct PlotError {
    pub figure: String,
    pub message: String,
}

/// Grid lines: faint, so the data stand out.
const LIGHT: RGBColor = RGBColor(240, 240, 240);
const GRID: RGBColor = RGBColor(210, 210, 210);

const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// The figure as an SVG document.
pub fn svg(figure: &Figure) -> Result<String, PlotError> {
    let mut text = String::new();
    let fail = |e: &dyn std::fmt::Display| PlotError {
        figure: figure.title.clone(),
        message: e.to_string(),
    };
    {
        let height = 60 + 320 * figure.panels.len().max(1) as u32;
        let root = SVGBackend::with_string(&mut text, (900, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(&e))?;
        let root = root.margin(16, 8, 8, 8);
        let root = root
            .titled(&figure.title, ("sans-serif", 20))
            .map_err(|e| fail(&e))?;
        for (panel, area) in figure
            .panels
            .iter()
            .zip(root.split_evenly((figure.panels.len().max(1), 1)))
        {
            draw_panel(figure, panel, &area).map_err(|e| fail(&e))?;
        }
        root.present().map_err(|e| fail(&e))?;
    }
    Ok(text)
}

type Area<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;

fn draw_panel(
    figure: &Figure,
    panel: &Panel,
    area: &Area,
) -> Result<(), DrawingAreaErrorKind<std::io::Error>> {
    let points = panel.series.iter().flat_map(|s| s.points.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, m, lo, hi) in points {
        (x0, x1) = (x0.min(x), x1.max(x));
        (y0, y1) = (y0.min(lo.min(m)), y1.max(hi.max(m)));
    }
    if x0 > x1 {
        (x0, x1, y0, y1) = (1.0, 2.0, 0.0, 1.0);
    }
    let pad = ((y1 - y0) * 0.08).max(1e-6);
    let (y0, y1) = (y0 - pad, y1 + pad);
    let mut builder = ChartBuilder::on(area);
    builder
        .caption(&panel.title, ("sans-serif", 16))
        .margin(12)
        .margin_right(200)
        .x_label_area_size(44)
        .y_label_area_size(70);
    if figure.log_x {
        let (x0, x1) = (x0 / 1.3, x1 * 1.3);
        let chart = builder.build_cartesian_2d((x0..x1).log_scale(), y0..y1)?;
        draw_chart(chart, figure, panel)?;
    } else {
        let span = ((x1 - x0) * 0.05).max(1e-6);
        let chart = builder.build_cartesian_2d(x0 - span..x1 + span, y0..y1)?;
        draw_chart(chart, figure, panel)?;
    }
    legend(panel, area)
}

/// The legend in the panel's right margin, where it hides none of the data.
fn legend(panel: &Panel, area: &Area) -> Result<(), DrawingAreaErrorKind<std::io::Error>> {
    let (width, _) = area.dim_in_pixel();
    let x = width as i32 - 190;
    for (k, series) in panel.series.iter().enumerate() {
        let color = COLORS[k % COLORS.len()];
        let y = 50 + 20 * k as i32;
        area.draw(&PathElement::new(
            [(x, y), (x + 22, y)],
            color.stroke_width(3),
        ))?;
        area.draw(&Text::new(
            series.label.clone(),
            (x + 30, y - 7),
            ("sans-serif", 13).into_font(),
        ))?;
    }
    Ok(())
}

/// Whole numbers without decimals (team sizes, budgets), others with two.
fn tick(x: &f64) -> String {
    if (x - x.round()).abs() < 1e-9 {
        format!("{x:.0}")
    } else {
        format!("{x:.2}")
    }
}

/// The mesh with the figure's axis titles, then the panel's series.
fn draw_chart<'a, X>(
    mut chart: ChartContext<
        'a,
        SVGBackend<'a>,
        Cartesian2d<X, plotters::coord::types::RangedCoordf64>,
    >,
    figure: &Figure,
    panel: &Panel,
) -> Result<(), DrawingAreaErrorKind<std::io::Error>>
where
    X: Ranged<ValueType = f64> + plotters::coord::ranged1d::ValueFormatter<f64>,
{
    chart
        .configure_mesh()
        .light_line_style(LIGHT)
        .bold_line_style(GRID)
        .x_desc(&figure.x_label)
        .y_desc(&panel.y_label)
        .label_style(("sans-serif", 13))
        .x_labels(16)
        .x_label_formatter(&tick)
        .draw()?;
    draw_series(&mut chart, panel)
}

fn draw_series<'a, X>(
    chart: &mut ChartContext<
        'a,
        SVGBackend<'a>,
        Cartesian2d<X, plotters::coord::types::RangedCoordf64>,
    >,
    panel: &Panel,
) -> Result<(), DrawingAreaErrorKind<std::io::Error>>
where
    X: Ranged<ValueType = f64>,
{
    for (k, series) in panel.series.iter().enumerate() {
        let color = COLORS[k % COLORS.len()];
        let line = series.points.iter().map(|&(x, m, _, _)| (x, m));
        chart.draw_series(LineSeries::new(line, color.stroke_width(2)))?;
        chart.draw_series(
            series
                .points
                .iter()
                .map(|&(x, m, lo, hi)| ErrorBar::new_vertical(x, lo, m, hi, color.filled(), 8)),
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_figure_has_its_titles_labels_and_one_line_per_series() {
        let figure = Figure {
            title: "freeloaders against budget".into(),
            x_label: "training episodes".into(),
            log_x: true,
            panels: vec![Panel {
                title: "freeloaders".into(),
                y_label: "robots".into(),
                series: ["shared", "coma"]
                    .iter()
                    .map(|m| Series {
                        label: m.to_string(),
                        points: vec![(10.0, 3.0, 2.0, 4.0), (40.0, 1.0, 0.5, 1.5)],
                    })
                    .collect(),
            }],
        };
        let svg = svg(&figure).unwrap();
        for text in [
            "freeloaders against budget",
            "training episodes",
            "robots",
            "shared",
            "coma",
        ] {
            assert!(svg.contains(text), "{text} missing");
        }
        for color in ["#1F77B4", "#D62728"] {
            let line = format!("stroke=\"{color}\" stroke-width=\"2\"");
            let mark = format!("stroke=\"{color}\" stroke-width=\"3\"");
            assert_eq!(svg.matches(&line).count(), 1, "one line per series");
            assert_eq!(svg.matches(&mark).count(), 1, "one legend mark per series");
        }
    }
}
