//! The team-size study's figure: the freeloaders' P(effort) against team size, one line per
//! (method, budget), with 95% bootstrap intervals over seeds.

use super::study::ScalingRow;
use crate::plot::{Dash, Figure, Panel, PlotError, Series, svg};
use crate::scenario::ScalingConfig;
use crate::stats::mean_ci95;

/// The figure as SVG.
pub fn scaling_svg(c: &ScalingConfig, rows: &[ScalingRow]) -> Result<String, PlotError> {
    let mut series = Vec::new();
    for method in &c.methods {
        for (k, &steps) in c.steps.iter().enumerate() {
            let points = c
                .agents
                .iter()
                .map(|&n| {
                    let ps: Vec<f64> = rows
                        .iter()
                        .filter(|r| r.method == *method && r.n == n && r.steps == steps)
                        .map(|r| r.p_others)
                        .collect();
                    let (m, lo, hi) = mean_ci95(&ps);
                    (n as f64, m, lo, hi)
                })
                .collect();
            series.push(Series {
                label: format!("{method}, {steps} plays"),
                // One colour a method, one line style a budget.
                dash: if k == 0 { Dash::Solid } else { Dash::Dashed },
                ..Series::fleet(&method.to_string(), points)
            });
        }
    }
    svg(&Figure {
        title: format!(
            "{}: the freeloaders' effort against team size ({} seeds)",
            c.name, c.seeds
        ),
        x_label: "team size n (agents; agent 0 useful, the others' effort costs the team)".into(),
        log_x: true,
        ticks_at_data: true,
        interval: format!(
            "means over {} seeds; error bars: 95% bootstrap intervals; lines at the same n are shifted apart a little",
            c.seeds
        ),
        panels: vec![Panel {
            title: "freeloaders' P(effort) after training".into(),
            y_label: "P(effort)".into(),
            series,
            marks: Vec::new(),
        }],
    })
}
