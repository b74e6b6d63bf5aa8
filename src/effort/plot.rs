//! The team-size study's figure.

use super::study::ScalingRow;
use crate::scenario::ScalingConfig;

/// A line chart (SVG) of the freeloaders' mean P(effort) against team size, one line per
/// (method, budget), log-scaled team size.
pub fn scaling_svg(c: &ScalingConfig, rows: &[ScalingRow]) -> String {
    let (w, h, m) = (720.0, 420.0, 60.0);
    let ns: Vec<f64> = c.agents.iter().map(|&n| (n as f64).ln()).collect();
    let (lo, hi) = (
        ns.iter().cloned().fold(f64::MAX, f64::min),
        ns.iter().cloned().fold(f64::MIN, f64::max),
    );
    let x = |n: usize| m + ((n as f64).ln() - lo) / (hi - lo).max(1e-9) * (w - 2.0 * m - 140.0);
    let y = |p: f64| h - m - p * (h - 2.0 * m);
    let colors = [
        "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#7f7f7f",
    ];
    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
         <text x=\"{m}\" y=\"24\" font-size=\"14\">Freeloaders' mean P(effort) against team size (mean over seeds)</text>\n\
         <line x1=\"{m}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"black\"/>\n<line x1=\"{m}\" y1=\"{m}\" x2=\"{m}\" y2=\"{}\" stroke=\"black\"/>\n",
        h - m,
        w - m - 140.0,
        h - m,
        h - m
    );
    for p in [0.0, 0.25, 0.5, 0.75, 1.0] {
        svg += &format!(
            "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{p:.2}</text>\n",
            m - 6.0,
            y(p) + 4.0
        );
    }
    for &n in &c.agents {
        svg += &format!(
            "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">n = {n}</text>\n",
            x(n),
            h - m + 18.0
        );
    }
    let mut k = 0;
    for method in &c.methods {
        for &steps in &c.steps {
            let color = colors[k % colors.len()];
            let points: Vec<String> = c
                .agents
                .iter()
                .map(|&n| {
                    let ps: Vec<f64> = rows
                        .iter()
                        .filter(|r| r.method == *method && r.n == n && r.steps == steps)
                        .map(|r| r.p_others)
                        .collect();
                    let mean = ps.iter().sum::<f64>() / ps.len().max(1) as f64;
                    format!("{:.1},{:.1}", x(n), y(mean))
                })
                .collect();
            let dash = if steps == c.steps[0] { "4,3" } else { "none" };
            svg += &format!(
                "<polyline fill=\"none\" stroke=\"{color}\" stroke-width=\"2\" stroke-dasharray=\"{dash}\" points=\"{}\"/>\n",
                points.join(" ")
            );
            svg += &format!(
                "<text x=\"{}\" y=\"{}\" fill=\"{color}\">{method}, {steps} steps</text>\n",
                w - m - 130.0,
                m + 16.0 * k as f64
            );
            k += 1;
        }
    }
    svg + "</svg>\n"
}
