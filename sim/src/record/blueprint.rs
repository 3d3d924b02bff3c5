//! The layout a recording carries: the 3D scene large on the left; on the right the three 2D
//! ellipse views over the time series (e_K and CMS like the paper's Fig. 6, forces, depth); the
//! time panel on `sim_time`.

/// The layout.
pub fn blueprint() -> rerun::blueprint::Blueprint {
    use rerun::blueprint::{
        Blueprint, Horizontal, Spatial2DView, Spatial3DView, TimePanel, TimeSeriesView, Vertical,
    };
    let planes = Horizontal::new(["xy", "xz", "yz"].map(|p| {
        Spatial2DView::new(format!("ellipse {p}"))
            .with_origin(format!("ellipses/{p}"))
            .into()
    }));
    let series = Vertical::new([
        Horizontal::new([
            TimeSeriesView::new("e_K").with_origin("metrics/e_K").into(),
            TimeSeriesView::new("k_cms")
                .with_contents(["metrics/k_cms1", "metrics/k_cms2"])
                .into(),
        ])
        .into(),
        Horizontal::new([
            TimeSeriesView::new("F/T and contact forces")
                .with_origin("forces")
                .into(),
            TimeSeriesView::new("insertion depth")
                .with_origin("metrics/depth_m")
                .into(),
        ])
        .into(),
    ]);
    Blueprint::new(
        Horizontal::new([
            Spatial3DView::new("cell").with_origin("world").into(),
            Vertical::new([planes.into(), series.into()]).into(),
        ])
        .with_column_shares([0.6, 0.4]),
    )
    .with_time_panel(TimePanel::new().with_timeline("sim_time"))
}
