//! `cdsim compare`: the paper's claim made physical — cds_cms, cms_only, the same-trace fixed
//! profile and an isotropic stiffness of each scenario in the physics, as one table.

use std::io::Write;
use std::path::{Path, PathBuf};

use cdsim_controller::controller::Mode;

use crate::error::{Error, Result};
use crate::run::controllers::Registry;
use crate::run::paper::PaperController;
use crate::scenario::loaded::Scenario;
use crate::scenario::tables::StiffnessSpec;
use crate::studies::baseline::file::Entry;
use crate::studies::baseline::runs::{run_entry, stdout_error};

/// The `fixed` baseline of the comparison: the scenario's K_J profile scaled so that the start's
/// translational K_c has the trace of K_des (the same stiffness budget, not shaped).
pub fn same_trace_fixed(scenario: &Scenario) -> Result<Scenario> {
    let cell = scenario.cell();
    let q0 = scenario.start_configuration(&cell)?;
    let k0 = scenario.joint_stiffness();
    let k_c = cdsim_controller::stiffness::cartesian_stiffness(&cell.state(&q0).j_rel, &k0, None)
        .map_err(|cause| Error::Controller {
        what: format!("{}: K_c at the start", scenario.path.display()),
        cause,
    })?;
    let k_des = scenario.k_desired();
    let c = k_des.fixed_view::<3, 3>(0, 0).trace() / k_c.fixed_view::<3, 3>(0, 0).trace();
    scenario.edited(|s| {
        for k in s
            .arm_a
            .joint_stiffness
            .iter_mut()
            .chain(s.arm_b.joint_stiffness.iter_mut())
        {
            *k *= c;
        }
        s.controller.cds.mode = Mode::Fixed;
    })
}

/// The isotropic run of the comparison: the scenario with K_des's translational block replaced by
/// its value along the hole axis in every direction (as stiff sideways as along the hole: what
/// pushing through friction needs without shaping), tracked by cds_cms.
pub fn isotropic(scenario: &Scenario) -> Result<Scenario> {
    let k_des = scenario.k_desired();
    let a = scenario.spec().object.hole_axis.index();
    let axial = k_des[(a, a)];
    let mut k = k_des;
    for i in 0..3 {
        for j in 0..3 {
            k[(i, j)] = if i == j { axial } else { 0.0 };
        }
    }
    scenario.edited(|s| {
        s.stiffness = StiffnessSpec {
            matrix: Some(crate::json_matrix::rows(&k)),
            ..Default::default()
        };
        s.controller.cds.mode = Mode::CdsCms;
    })
}

/// `cdsim compare`: cds_cms, cms_only, the same-trace fixed profile and the isotropic stiffness of
/// each scenario in the physics, as a markdown table (e_K against each run's own target); each run's summary is also written to `summaries` if given
/// (`<scenario>_<label>.json`).
pub fn compare_modes(
    paths: &[PathBuf],
    summaries: Option<&Path>,
    registry: &Registry,
    out: &mut dyn Write,
) -> Result<()> {
    let header = "| scenario | mode | e_K final | success | jammed | time to insert (s) | peak lateral force (N) | peak axial force (N) | insertion work (mJ) |\n|---|---|---|---|---|---|---|---|---|\n";
    // Every scenario is checked before the first run or line.
    let scenarios: Vec<Scenario> = paths
        .iter()
        .map(|p| registry.load(p))
        .collect::<Result<_>>()?;
    out.write_all(header.as_bytes()).map_err(stdout_error)?;
    for scenario in scenarios {
        let kind = scenario.spec().controller.kind.clone();
        let runs = [
            (
                "cds_cms",
                "cds_cms",
                scenario.clone(),
                Entry::Paper(Mode::CdsCms),
            ),
            (
                "cms_only",
                "cms_only",
                scenario.clone(),
                Entry::Paper(Mode::CmsOnly),
            ),
            (
                "fixed (same trace)",
                "fixed_same_trace",
                same_trace_fixed(&scenario)?,
                Entry::Paper(Mode::Fixed),
            ),
            (
                "isotropic (K_des axial in every direction)",
                "isotropic",
                isotropic(&scenario)?,
                Entry::Paper(Mode::CdsCms),
            ),
        ]
        .into_iter()
        // The scenario's own controller kind, when it is not the paper's.
        .chain((kind != PaperController::NAME).then(|| {
            (
                kind.as_str(),
                kind.as_str(),
                scenario.clone(),
                Entry::Kind(kind.clone()),
            )
        }));
        for (label, file_label, s, entry) in runs {
            let r = run_entry(&s, &entry, registry)?;
            if let Some(dir) = summaries {
                r.write(&dir.join(format!("{}_{file_label}.json", scenario.spec().name)))?;
            }
            let p = r.physics.clone().unwrap_or_default();
            let row = format!(
                "| {} | {label} | {:.1} % | {} | {} | {} | {:.2} | {:.2} | {:.2} |\n",
                scenario.spec().name,
                100.0 * r.e_k_final,
                if p.success { "yes" } else { "no" },
                p.jam_time_s.map_or("no".into(), |t| format!(
                    "{} at {t:.3} s",
                    if p.wedged { "wedged" } else { "yes" }
                )),
                p.time_to_insert_s.map_or("—".into(), |t| format!("{t:.3}")),
                p.peak_lateral_force_n,
                p.peak_axial_force_n,
                1e3 * p.insertion_work_j
            );
            out.write_all(row.as_bytes()).map_err(stdout_error)?;
        }
    }
    Ok(())
}
