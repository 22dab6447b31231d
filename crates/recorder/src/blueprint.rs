//! The viewer layout: the 2D world beside a column of consistency plots, and a grid for Monte-Carlo series.

use rerun::blueprint::components::PlayState;
use rerun::blueprint::{
    Blueprint, ContainerLike, Grid, Horizontal, Spatial2DView, Tabs, TextLogView, TimePanel,
    TimeSeriesView, Vertical,
};

use crate::paths;

/// The layout for what has been logged so far: the single-run views when a world was logged, one time-series
/// view per Monte-Carlo series name; both as tabs when there are both, the Monte-Carlo one first (a study's
/// recording is about its statistics; the single run is there to look at one run). `None` when there is nothing.
pub fn layout(with_world: bool, mc_names: &[String]) -> Option<Blueprint> {
    let run = with_world.then(run_layout);
    let mc = (!mc_names.is_empty()).then(|| mc_layout(mc_names));
    let root: ContainerLike = match (run, mc) {
        (Some(run), Some(mc)) => Tabs::new([
            mc.with_name("Monte-Carlo").into(),
            run.with_name("run").into(),
        ])
        .into(),
        (Some(run), None) => run.into(),
        (None, Some(mc)) => mc.into(),
        (None, None) => return None,
    };
    Some(
        Blueprint::new(root).with_auto_views(false).with_time_panel(
            TimePanel::new()
                .with_timeline(paths::STEP)
                .with_play_state(PlayState::Following),
        ),
    )
}

fn run_layout() -> Horizontal {
    // The view's origin is the root, above `world`, so that the y-flip logged on `world` applies.
    let world = Spatial2DView::new("world")
        .with_origin("/")
        .with_contents(["+ /world/**"]);
    let plots = Vertical::new([
        TimeSeriesView::new("error (m, rad)")
            .with_origin("/plots/error")
            .into(),
        TimeSeriesView::new("pose NEES")
            .with_origin("/plots/nees")
            .into(),
        TimeSeriesView::new("NIS").with_origin("/plots/nis").into(),
        Tabs::new([
            Spatial2DView::new("correlation")
                .with_origin("/matrix")
                .into(),
            TextLogView::new("events").with_origin("/log").into(),
        ])
        .into(),
    ])
    .with_row_shares([1.0, 1.0, 1.0, 1.6]);
    Horizontal::new([world.into(), plots.into()]).with_column_shares([3.0, 2.0])
}

fn mc_layout(names: &[String]) -> Grid {
    Grid::new(names.iter().map(|name| {
        TimeSeriesView::new(name.as_str())
            .with_origin(format!("/{}/{name}", paths::MC))
            .into()
    }))
}
