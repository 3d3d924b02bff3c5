//! The shipped scenarios, their URDF and their baselines, compiled into the module so that an
//! installed package has them wherever it runs (the repository keeps one copy, under `assets/`).
//! `cdsim.scenario_path` writes them out once, keeping their folders (a scenario names its URDF
//! as `../urdf/…`).

/// `(path under assets/, text)`.
pub const ASSETS: [(&str, &str); 7] = [
    (
        "scenarios/hole_x.toml",
        include_str!("../../assets/scenarios/hole_x.toml"),
    ),
    (
        "scenarios/hole_y.toml",
        include_str!("../../assets/scenarios/hole_y.toml"),
    ),
    (
        "scenarios/hole_z.toml",
        include_str!("../../assets/scenarios/hole_z.toml"),
    ),
    (
        "urdf/kuka_lwr4.urdf",
        include_str!("../../assets/urdf/kuka_lwr4.urdf"),
    ),
    (
        "baselines/hole_x.json",
        include_str!("../../assets/baselines/hole_x.json"),
    ),
    (
        "baselines/hole_y.json",
        include_str!("../../assets/baselines/hole_y.json"),
    ),
    (
        "baselines/hole_z.json",
        include_str!("../../assets/baselines/hole_z.json"),
    ),
];
