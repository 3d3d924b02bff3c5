//! `cdsim place`: both arms' start postures for a scenario's frames. Arm A puts the hole mouth
//! Σ_obj at `object.world_pose`; arm B puts the peg tip on the hole axis, `approach` in front of
//! the mouth, the peg pointing into the hole. Each arm's inverse kinematics starts from many
//! deterministic postures ([`cdsim_controller::ik::solve_all`]); of the solutions at least half
//! as far from a singularity as each arm's best, the pair kept has the largest joint-limit margin
//! (the smaller of the two arms') among those whose misaligned start solves and that the physics
//! finds free of collision.

use std::fmt;

use cdsim_controller::dual_arm;
use cdsim_controller::ik;
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::Serialize;

use crate::error::{Error, Result};
use crate::scenario::loaded::Scenario;

/// Settings of [`place`].
#[derive(Clone, Copy, Debug)]
pub struct PlaceOptions {
    /// Distance of the peg tip from the mouth along the hole axis, m.
    pub approach: f64,
    /// IK starts per arm.
    pub starts: usize,
    /// Seed of the starts.
    pub seed: u64,
    /// Pairs checked for collision before giving up.
    pub max_pairs: usize,
}

impl Default for PlaceOptions {
    fn default() -> Self {
        Self {
            approach: 0.02,
            starts: 300,
            seed: 12345,
            max_pairs: 200,
        }
    }
}

/// The postures found.
#[derive(Clone, Debug, Serialize)]
pub struct Placement {
    pub q_a: Vec<f64>,
    pub q_b: Vec<f64>,
    /// Joint-limit margins, rad.
    pub margin_a: f64,
    pub margin_b: f64,
    /// Distinct IK solutions per arm.
    pub solutions: [usize; 2],
    /// Pairs refused for a collision before this one.
    pub in_collision: usize,
}

/// `T_obj_tool` at the approach pose: the tip `approach` out along the hole axis, z_T into the
/// hole, x_T along the next axis of Σ_obj (the shipped cells' orientation).
pub fn approach_pose(axis: usize, approach: f64) -> Isometry3<f64> {
    let e = |i: usize| Vector3::ith(i % 3, 1.0);
    let r = Matrix3::from_columns(&[e(axis + 1), -e(axis + 2), -e(axis)]);
    Isometry3::from_parts(
        Translation3::from(e(axis) * approach),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r)),
    )
}

/// Solves both arms' start postures of `scenario`.
pub fn place(scenario: &Scenario, opts: &PlaceOptions) -> Result<Placement> {
    let s = scenario.spec();
    let cell = scenario.cell();
    let t_world_obj = s.object.world_pose();
    let t_world_tool = t_world_obj * approach_pose(s.object.hole_axis.index(), opts.approach);
    let targets = [
        cell.t_world_base_a.inverse() * t_world_obj * cell.t_flange_obj.inverse(),
        cell.t_world_base_b.inverse() * t_world_tool * cell.t_flange_tool.inverse(),
    ];
    let unreachable = |cause| Error::Field {
        path: scenario.path.clone(),
        cause,
    };
    let sols_a = ik::solve_all(
        &cell.arm_a,
        &targets[0],
        opts.starts,
        opts.seed,
        "arm A at the hole mouth (object.world_pose)",
    )
    .map_err(unreachable)?;
    let sols_b = ik::solve_all(
        &cell.arm_b,
        &targets[1],
        opts.starts,
        opts.seed,
        "arm B at the approach pose",
    )
    .map_err(unreachable)?;
    let (sols_a, sols_b) = (
        well_conditioned(&cell.arm_a, sols_a),
        well_conditioned(&cell.arm_b, sols_b),
    );
    let mut pairs: Vec<(usize, usize, f64)> = (0..sols_a.len())
        .flat_map(|i| (0..sols_b.len()).map(move |j| (i, j)))
        .map(|(i, j)| (i, j, sols_a[i].1.min(sols_b[j].1)))
        .collect();
    pairs.sort_by(|x, y| y.2.total_cmp(&x.2).then((x.0 + x.1).cmp(&(y.0 + y.1))));
    let mut last_collision = String::new();
    for (n, (i, j, _)) in pairs.iter().take(opts.max_pairs).enumerate() {
        let (qa, qb) = (&sols_a[*i].0, &sols_b[*j].0);
        let q = dual_arm::join(qa, qb);
        // The run starts from the misaligned pose (`task.misalignment_*`), solved from q_init.
        let placed = scenario.edited(|s| {
            s.arm_a.q_init = qa.iter().copied().collect();
            s.arm_b.q_init = qb.iter().copied().collect();
        })?;
        if let Err(e) = placed.start_configuration(&cell) {
            last_collision = e.to_string();
            continue;
        }
        match crate::run::runner::check_start(scenario, &q) {
            Ok(()) => {
                return Ok(Placement {
                    q_a: qa.iter().copied().collect(),
                    q_b: qb.iter().copied().collect(),
                    margin_a: sols_a[*i].1,
                    margin_b: sols_b[*j].1,
                    solutions: [sols_a.len(), sols_b.len()],
                    in_collision: n,
                });
            }
            Err(e) => last_collision = e.to_string(),
        }
    }
    Err(Error::Request {
        path: scenario.path.clone(),
        message: format!(
            "no start posture: all {} pairs of IK solutions tried ({} for arm A, {} for arm B) are in collision or leave no misaligned start; the last: {}",
            pairs.len().min(opts.max_pairs),
            sols_a.len(),
            sols_b.len(),
            last_collision
                .split_once(": the start pose is in collision: ")
                .map_or(last_collision.as_str(), |x| x.1)
        ),
    })
}

/// The solutions at least half as far from a singularity as the best (the smallest singular
/// value of the flange's Jacobian, `[v; ω]` rows): the largest joint-limit margin alone picks a
/// stretched arm when the limits are symmetric (an iiwa at q = 0).
fn well_conditioned(
    chain: &cdsim_controller::SerialChain,
    sols: Vec<(cdsim_controller::ArmVector, f64)>,
) -> Vec<(cdsim_controller::ArmVector, f64)> {
    let sigma = |q: &cdsim_controller::ArmVector| {
        let state = chain.forward(q);
        let j = cdsim_controller::kinematics::point_jacobian(
            &state,
            &state.t_base_tip.translation.vector,
        );
        (j * j.transpose())
            .symmetric_eigenvalues()
            .min()
            .max(0.0)
            .sqrt()
    };
    let sigmas: Vec<f64> = sols.iter().map(|(q, _)| sigma(q)).collect();
    let best = sigmas.iter().copied().fold(0.0, f64::max);
    sols.into_iter()
        .zip(sigmas)
        .filter(|(_, s)| *s >= 0.5 * best)
        .map(|(x, _)| x)
        .collect()
}

fn fmt_q(q: &[f64]) -> String {
    q.iter()
        .map(|v| format!("{v:.10}"))
        .collect::<Vec<_>>()
        .join(", ")
}

impl fmt::Display for Placement {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "# cdsim place: joint-limit margins A {:.1}°, B {:.1}° ({} and {} IK solutions; {} pairs in collision before this one)",
            self.margin_a.to_degrees(),
            self.margin_b.to_degrees(),
            self.solutions[0],
            self.solutions[1],
            self.in_collision
        )?;
        writeln!(f, "arm_a.q_init = [{}]", fmt_q(&self.q_a))?;
        writeln!(f, "arm_b.q_init = [{}]", fmt_q(&self.q_b))
    }
}

/// `text` (a scenario file) with both arms' `q_init` replaced by `p`'s, everything else (the
/// comments included) as it was.
pub fn write_into(text: &str, p: &Placement) -> std::result::Result<String, String> {
    let mut doc: toml_edit::DocumentMut = text.parse().map_err(|e| format!("{e}"))?;
    for (arm, q) in [("arm_a", &p.q_a), ("arm_b", &p.q_b)] {
        let table = doc
            .get_mut(arm)
            .and_then(|t| t.as_table_like_mut())
            .ok_or_else(|| format!("[{arm}] is not a table"))?;
        let mut array = toml_edit::Array::new();
        for v in q.iter() {
            array.push((v * 1e10).round() / 1e10);
        }
        let old = table.get("q_init").and_then(|v| v.as_value()).cloned();
        let mut value = toml_edit::Value::Array(array);
        if let Some(old) = old {
            *value.decor_mut() = old.decor().clone();
        }
        table.insert("q_init", toml_edit::Item::Value(value));
    }
    Ok(doc.to_string())
}
