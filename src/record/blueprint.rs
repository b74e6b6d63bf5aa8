//! The layouts a recording opens with (rerun blueprints): the episodes as a side-by-side
//! comparison of the fleets, and the training curves of every module together.

use rerun::blueprint::components::{PanelState, PlayState, TimeRange};
use rerun::blueprint::{
    Blueprint, BlueprintPanel, ContainerLike, Grid, Horizontal, SelectionPanel, Spatial2DView,
    StateTimelineView, Tabs, TextLogView, TimePanel, TimeSeriesView, Vertical,
};
use rerun::external::re_sdk_types::blueprint::archetypes::{PlotLegend, TimeAxis, ViewBlueprint};
use rerun::external::re_sdk_types::datatypes;
use rerun::log::{Chunk, LogMsg};

/// A fleet the recording shows.
pub struct RecordedFleet {
    /// Its root entity path (the fleet's name).
    pub root: String,
    pub robots: usize,
    /// Whether it has a credit signal (a trained fleet).
    pub credit: bool,
}

/// The entity paths of one leaf for every robot of a fleet.
fn per_robot(fleet: &RecordedFleet, leaf: &str) -> Vec<String> {
    (0..fleet.robots)
        .map(|id| format!("/{}/robots/{id}/{leaf}", fleet.root))
        .collect()
}

/// One view per fleet side by side, each made by `view`, under `name`.
fn side_by_side(
    name: &str,
    fleets: &[RecordedFleet],
    view: impl Fn(&RecordedFleet) -> ContainerLike,
) -> ContainerLike {
    Horizontal::new(fleets.iter().map(view))
        .with_name(name)
        .into()
}

/// Columns of the maps' grid: one row up to three fleets, else two rows.
fn map_columns(fleets: usize) -> u32 {
    match fleets {
        0..=3 => fleets.max(1) as u32,
        n => n.div_ceil(2) as u32,
    }
}

/// The side panels folded away, so the views get the window.
fn folded(blueprint: Blueprint) -> Blueprint {
    blueprint
        .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
}

/// The episodes: the fleets' maps in a grid on top (every map the same size, each framing its
/// whole layout); below, tabs for battery, state, credit, team reward, orders completed and
/// events with one view per fleet; paused at the start of `sim_time`.
pub fn episodes(fleets: &[RecordedFleet]) -> Blueprint {
    let maps: ContainerLike = Grid::new(fleets.iter().map(|f| -> ContainerLike {
        Spatial2DView::new(f.root.clone())
            .with_origin(format!("/{}", f.root))
            .with_contents([format!("/{}/**", f.root)])
            .into()
    }))
    .with_name("maps")
    .with_grid_columns(map_columns(fleets.len()))
    .into();
    let series = |leaf: &'static str| {
        move |f: &RecordedFleet| -> ContainerLike {
            TimeSeriesView::new(format!("{} {leaf}", f.root))
                .with_origin(format!("/{}/robots", f.root))
                .with_contents(per_robot(f, leaf))
                .into()
        }
    };
    let trained: Vec<RecordedFleet> = fleets
        .iter()
        .filter(|f| f.credit)
        .map(|f| RecordedFleet {
            root: f.root.clone(),
            robots: f.robots,
            credit: true,
        })
        .collect();
    let mut tabs: Vec<ContainerLike> = vec![
        side_by_side("battery", fleets, series("battery")),
        side_by_side("state", fleets, |f| {
            StateTimelineView::new(format!("{} state", f.root))
                .with_origin(format!("/{}/robots", f.root))
                .with_contents(per_robot(f, "phase"))
                .into()
        }),
    ];
    if !trained.is_empty() {
        tabs.push(side_by_side("credit", &trained, series("credit")));
    }
    // Reward (about 0 to 1 a step) and orders completed (tens) on plots of their own.
    for (tab, leaf) in [("team reward", "reward"), ("orders completed", "completed")] {
        tabs.push(side_by_side(tab, fleets, |f| {
            TimeSeriesView::new(format!("{} {tab}", f.root))
                .with_origin(format!("/{}/team", f.root))
                .with_contents([format!("/{}/team/{leaf}", f.root)])
                .into()
        }));
    }
    tabs.push(side_by_side("events", fleets, |f| {
        TextLogView::new(format!("{} events", f.root))
            .with_origin(format!("/{}/events", f.root))
            .with_contents([format!("/{}/events", f.root)])
            .into()
    }));
    let root = Vertical::new([maps, Tabs::new(tabs).into()]).with_row_shares([3.0, 2.0]);
    folded(Blueprint::new(root)).with_time_panel(
        TimePanel::new()
            .with_timeline("sim_time")
            .with_play_state(PlayState::Paused),
    )
}

/// The training curves: one plot per metric (`return`, `orders_per_hour`, `freeloaders`,
/// and `fidelity/<truth>` for each truth, those logged) with every module's curve, on
/// `episode`.
pub fn training(modules: &[String], metrics: &[String]) -> Blueprint {
    let plots: Vec<ContainerLike> = metrics
        .iter()
        .map(|metric| -> ContainerLike {
            let title = match metric.strip_prefix("fidelity/") {
                Some(truth) => format!("fidelity against {truth}"),
                None => format!("training {metric}"),
            };
            TimeSeriesView::new(title)
                .with_origin("/training")
                .with_contents(
                    modules
                        .iter()
                        .map(|m| format!("/training/{m}/{metric}/**"))
                        .collect::<Vec<_>>(),
                )
                .into()
        })
        .collect();
    folded(Blueprint::new(Vertical::new(plots))).with_time_panel(
        TimePanel::new()
            .with_timeline("episode")
            .with_play_state(PlayState::Paused),
    )
}

/// `messages` (a recording with its blueprint) with every time series view of the blueprint
/// showing the whole timeline and no legend over its plot, properties rerun 0.36.3's Rust
/// blueprint API does not set: they are logged into the same blueprint store, at the view's
/// own entity, before the message that activates the blueprint.
pub fn whole_episode_plots(mut messages: Vec<LogMsg>) -> Result<Vec<LogMsg>, String> {
    let Some(blueprint) = messages.iter().find_map(|m| match m {
        LogMsg::SetStoreInfo(info) if info.info.store_id.kind() == rerun::StoreKind::Blueprint => {
            Some(info.info.store_id.clone())
        }
        _ => None,
    }) else {
        return Ok(messages);
    };
    let class = ViewBlueprint::descriptor_class_identifier().component;
    let mut plots: Vec<String> = Vec::new();
    for m in &messages {
        let LogMsg::ArrowMsg(store, arrow) = m else {
            continue;
        };
        if *store != blueprint {
            continue;
        }
        let Ok(chunk) = Chunk::from_arrow_msg(arrow) else {
            continue;
        };
        let is_plot = chunk
            .iter_slices::<String>(class)
            .flatten()
            .any(|c| c.as_str() == "TimeSeries");
        if is_plot {
            plots.push(chunk.entity_path().to_string());
        }
    }
    let (stream, storage) = rerun::RecordingStreamBuilder::new(blueprint.application_id().clone())
        .recording_id(blueprint.recording_id().clone())
        .blueprint()
        .memory()
        .map_err(|e| e.to_string())?;
    stream.set_time_sequence("blueprint", 0);
    for view in &plots {
        let view = view.trim_start_matches('/');
        stream
            .log(
                format!("{view}/TimeAxis"),
                &TimeAxis::new().with_view_range(TimeRange(datatypes::TimeRange::EVERYTHING)),
            )
            .map_err(|e| e.to_string())?;
        stream
            .log(
                format!("{view}/PlotLegend"),
                &PlotLegend::new().with_visible(false),
            )
            .map_err(|e| e.to_string())?;
    }
    stream.flush_blocking().map_err(|e| e.to_string())?;
    let added: Vec<LogMsg> = storage
        .take()
        .into_iter()
        .filter(|m| matches!(m, LogMsg::ArrowMsg(..)))
        .collect();
    let at = messages
        .iter()
        .position(
            |m| matches!(m, LogMsg::BlueprintActivationCommand(c) if c.blueprint_id == blueprint),
        )
        .unwrap_or(messages.len());
    messages.splice(at..at, added);
    Ok(messages)
}
