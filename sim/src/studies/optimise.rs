//! `cdsim optimise-posture`: the best stiffness accuracy the cell can reach within a posture
//! budget, offline — the bound the online controller's front is measured against.
//!
//! The unknowns are the 5 null-space coordinates of the configuration and the two CMS values:
//! a configuration is reached from the start by walking along the null space of [J₁; J_R]
//! (object position and relative pose held, as in the task) in 10 steps, each followed by a
//! Gauss–Newton correction of both tasks; k_cms,i = exp(u_i) clamped to its bounds. The cost is
//! e_K plus a penalty growing from zero for a joint beyond the budget from its start or closer
//! than 0.02 rad to a limit. Nelder–Mead (`argmin`) from the start and from seeded random
//! points of the null space, the best kept.

use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;
use cdsim_controller::controller::ControllerConfig;
use cdsim_controller::limits::JointBounds;
use cdsim_controller::stiffness::{cartesian_stiffness, stiffness_error};
use cdsim_controller::task_priority::{TaskJacobian, null_space, object_jacobian};
use cdsim_controller::{CELL_DOF, CellVector, DualArmCell, Matrix6, Vector6};
use rand::{Rng, SeedableRng};
use serde::Serialize;

use crate::error::{Error, Result};
use crate::metrics::naturalness::{Naturalness, NaturalnessSummary};
use crate::scenario::loaded::Scenario;

const WALK_STEPS: usize = 10;
const PENALTY: f64 = 10.0;

/// The cell, the task held and the budget.
struct Problem {
    cell: DualArmCell,
    q0: CellVector,
    p_obj: nalgebra::Vector3<f64>,
    t_obj_tool: nalgebra::Isometry3<f64>,
    k_des: Matrix6,
    budget: f64,
    bounds: JointBounds,
    cms: cdsim_controller::cms::CmsProfile,
}

impl Problem {
    /// [J₁; J_R] and the task error at q.
    fn tasks(&self, q: &CellVector) -> (TaskJacobian, nalgebra::SVector<f64, 9>) {
        let s = self.cell.state(q);
        let mut j = TaskJacobian::zeros();
        j.fixed_rows_mut::<3>(0).copy_from(&object_jacobian(&s));
        j.fixed_rows_mut::<6>(3).copy_from(&s.j_rel);
        let mut e = nalgebra::SVector::<f64, 9>::zeros();
        e.fixed_rows_mut::<3>(0)
            .copy_from(&(self.p_obj - s.t_world_obj.translation.vector));
        let rel: Vector6 = cdsim_controller::ik::pose_error(&self.t_obj_tool, &s.t_obj_tool);
        e.fixed_rows_mut::<6>(3).copy_from(&rel);
        (j, e)
    }

    /// The configuration `x` (null-space coordinates) names: walked to from the start.
    fn configuration(&self, x: &[f64]) -> CellVector {
        let mut q = self.q0;
        let gamma = nalgebra::SVector::<f64, 5>::from_column_slice(&x[..5]) / WALK_STEPS as f64;
        for _ in 0..WALK_STEPS {
            let (j, _) = self.tasks(&q);
            let (n, _, _) = null_space(&j);
            q += n * gamma;
            for _ in 0..3 {
                let (j, e) = self.tasks(&q);
                let jjt = j * j.transpose() + nalgebra::SMatrix::<f64, 9, 9>::identity() * 1e-12;
                if let Some(c) = jjt.cholesky() {
                    q += j.transpose() * c.solve(&e);
                }
            }
        }
        q
    }

    fn k_cms(&self, x: &[f64]) -> [f64; 2] {
        [self.cms.clamp(x[5].exp()), self.cms.clamp(x[6].exp())]
    }

    fn penalty(&self, q: &CellVector) -> f64 {
        let mut p = 0.0;
        for i in 0..CELL_DOF {
            let over = ((q[i] - self.q0[i]).abs() - self.budget).max(0.0);
            let near =
                (0.02 - (q[i] - self.bounds.lower[i]).min(self.bounds.upper[i] - q[i])).max(0.0);
            p += PENALTY * (over + near) * (1.0 + over + near);
        }
        p
    }

    fn e_k(&self, q: &CellVector, k_cms: [f64; 2]) -> f64 {
        let s = self.cell.state(q);
        cartesian_stiffness(&s.j_rel, &self.cms.joint_stiffness(&k_cms), None)
            .map_or(10.0, |k| stiffness_error(&k, &self.k_des))
    }
}

/// The cost argmin minimises, borrowing the problem (one per start).
struct Cost<'a>(&'a Problem);

impl CostFunction for Cost<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, x: &Vec<f64>) -> std::result::Result<f64, argmin::core::Error> {
        let q = self.0.configuration(x);
        Ok(self.0.e_k(&q, self.0.k_cms(x)) + self.0.penalty(&q))
    }
}

/// The largest budget excess still called within the budget (0.05°): the penalty is smooth, so
/// the optimum may sit a hair beyond it.
pub const FEASIBLE_EXCESS_RAD: f64 = 8.7e-4;

/// The result of `cdsim optimise-posture`.
#[derive(Clone, Debug, Serialize)]
pub struct PostureOptimum {
    pub budget_deg: f64,
    #[serde(rename = "e_K")]
    pub e_k: f64,
    /// e_K with no null-space motion and the best two CMS values (CMS alone).
    #[serde(rename = "e_K_start")]
    pub e_k_start: f64,
    pub q_a: Vec<f64>,
    pub q_b: Vec<f64>,
    pub k_joint: Vec<f64>,
    pub k_cms: [f64; 2],
    /// Largest violation of the budget (rad; 0 when within) and of the held tasks (m, rad).
    pub budget_excess_rad: f64,
    pub task_residual: f64,
    /// Whether every joint ends within the budget (excess below [`FEASIBLE_EXCESS_RAD`]); when
    /// not, the task's own motion needs more than the budget, by about `budget_excess_rad`.
    pub feasible: bool,
    pub starts: usize,
    #[serde(flatten)]
    pub metrics: NaturalnessSummary,
}

impl Problem {
    /// The problem of `scenario` within `budget_deg` of its start: the task's last relative
    /// pose held (the peg inserted, where a run's e_K_final is measured), K_des, the joint
    /// bounds and the CMS profile.
    fn of(scenario: &Scenario, budget_deg: f64) -> Result<Self> {
        let cell = scenario.cell();
        let q0 = scenario.start_configuration(&cell)?;
        let s0 = cell.state(&q0);
        // The relative pose held is the task's last (the peg inserted), where a run's e_K_final is
        // measured; the budget counts from the start.
        let t_obj_tool = scenario
            .trajectory(&s0.t_obj_tool)
            .sample(scenario.spec().task.duration)
            .pose;
        let config: ControllerConfig = scenario.spec().controller.cds;
        let k0 = scenario.joint_stiffness();
        let cms = config.cms_profile(&k0).map_err(|cause| Error::Field {
            path: scenario.path.clone(),
            cause,
        })?;
        Ok(Problem {
            cell: cell.clone(),
            q0,
            p_obj: s0.t_world_obj.translation.vector,
            t_obj_tool,
            k_des: scenario.k_desired(),
            budget: budget_deg.to_radians(),
            bounds: JointBounds::of(&cell, config.max_joint_speed),
            cms,
        })
    }
}

/// Minimises e_K with every joint within `budget_deg` of its start (multi-start Nelder–Mead).
pub fn optimise(
    scenario: &Scenario,
    budget_deg: f64,
    starts: usize,
    seed: u64,
) -> Result<PostureOptimum> {
    // A joint cannot move more than half a turn from its start in any useful sense, and a
    // budget past every joint range only slows the search down.
    if !(budget_deg.is_finite() && (0.0..=180.0).contains(&budget_deg)) {
        return Err(Error::Request {
            path: scenario.path.clone(),
            message: format!("--budget must be in [0, 180] degrees, got {budget_deg}"),
        });
    }
    let problem = Problem::of(scenario, budget_deg)?;
    let q0 = problem.q0;
    let k0 = scenario.joint_stiffness();
    let fit = cdsim_controller::cms::fit_common_mode(&problem.cms, &k0);
    let u0 = [fit[0].ln(), fit[1].ln()];
    let run = |start: Vec<f64>, span: f64| -> Option<(Vec<f64>, f64)> {
        let mut simplex = vec![start.clone()];
        for i in 0..7 {
            let mut v = start.clone();
            v[i] += if i < 5 { span } else { 0.3 };
            simplex.push(v);
        }
        let solver = NelderMead::new(simplex).with_sd_tolerance(1e-7).ok()?;
        let res = Executor::new(Cost(&problem), solver)
            .configure(|st| st.max_iters(3000))
            .run()
            .ok()?;
        let st = res.state();
        Some((st.get_best_param()?.clone(), st.get_best_cost()))
    };
    let span = problem.budget.max(1e-3);
    // CMS alone: no null-space motion (the tasks' own), the two k_cms optimised.
    let q_tasks = problem.configuration(&[0.0; 7]);
    let mut start_best = f64::INFINITY;
    for a in [-1.0, -0.5, 0.0, 0.5, 1.0] {
        for b in [-1.0, -0.5, 0.0, 0.5, 1.0] {
            let x = vec![0.0, 0.0, 0.0, 0.0, 0.0, u0[0] + a, u0[1] + b];
            start_best = start_best.min(problem.e_k(&q_tasks, problem.k_cms(&x)));
        }
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut best: Option<(Vec<f64>, f64)> = None;
    for k in 0..starts.max(1) {
        let mut x = vec![0.0; 7];
        x[5] = u0[0];
        x[6] = u0[1];
        if k > 0 {
            for v in x.iter_mut().take(5) {
                *v = rng.random_range(-1.0..1.0) * problem.budget;
            }
        }
        if let Some(r) = run(x, span)
            && best.as_ref().is_none_or(|b| r.1 < b.1)
        {
            best = Some(r);
        }
    }
    let Some((x, _)) = best else {
        return Err(Error::Request {
            path: scenario.path.clone(),
            message: "the optimisation found no point".into(),
        });
    };
    let q = problem.configuration(&x);
    let k_cms = problem.k_cms(&x);
    let mut n = Naturalness::new(scenario, q0);
    n.record(&q);
    let (_, e) = problem.tasks(&q);
    let excess = (q - q0).amax().max(problem.budget) - problem.budget;
    Ok(PostureOptimum {
        budget_deg,
        e_k: problem.e_k(&q, k_cms),
        e_k_start: start_best,
        q_a: q.iter().take(7).copied().collect(),
        q_b: q.iter().skip(7).copied().collect(),
        k_joint: problem
            .cms
            .joint_stiffness(&k_cms)
            .iter()
            .copied()
            .collect(),
        k_cms,
        budget_excess_rad: excess,
        feasible: excess <= FEASIBLE_EXCESS_RAD,
        task_residual: e.amax(),
        starts: starts.max(1),
        metrics: n.summary(),
    })
}

/// The offline optimum at each of `budgets_deg` of joint change (12 starts, seed 1): the
/// front's bound as (largest joint change of either arm, deg; e_K), one point per budget.
pub fn offline_front(scenario: &Scenario, budgets_deg: &[f64]) -> Result<Vec<(f64, f64)>> {
    budgets_deg
        .iter()
        .map(|&budget| {
            let o = optimise(scenario, budget, 12, 1)?;
            let change = o
                .metrics
                .posture_change_max_rad
                .iter()
                .fold(0.0f64, |a, b| a.max(*b));
            Ok((change.to_degrees(), o.e_k))
        })
        .collect()
}

impl std::fmt::Display for PostureOptimum {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "optimise-posture, budget {}° per joint", self.budget_deg)?;
        writeln!(
            f,
            "  e_K                 {:.2} % (CMS alone: {:.2} %)",
            100.0 * self.e_k,
            100.0 * self.e_k_start
        )?;
        writeln!(
            f,
            "  k_cms               {:.1}, {:.1} N·m/rad",
            self.k_cms[0], self.k_cms[1]
        )?;
        writeln!(
            f,
            "  q_a (rad)           {:?}",
            self.q_a
                .iter()
                .map(|v| (v * 1e4).round() / 1e4)
                .collect::<Vec<_>>()
        )?;
        writeln!(
            f,
            "  q_b (rad)           {:?}",
            self.q_b
                .iter()
                .map(|v| (v * 1e4).round() / 1e4)
                .collect::<Vec<_>>()
        )?;
        let m = &self.metrics;
        writeln!(
            f,
            "  posture change      max {:.1}° / {:.1}°, budget excess {:.2}°, task residual {:.1e}",
            m.posture_change_max_rad[0].to_degrees(),
            m.posture_change_max_rad[1].to_degrees(),
            self.budget_excess_rad.to_degrees(),
            self.task_residual
        )?;
        if !self.feasible {
            writeln!(
                f,
                "  INFEASIBLE          the task's own motion needs {:.2}° more than the budget: \
                 give --budget ≥ {:.1}",
                self.budget_excess_rad.to_degrees(),
                (self.budget_deg + self.budget_excess_rad.to_degrees() + 0.05).ceil()
            )?;
        }
        writeln!(
            f,
            "  margin, manipulability, gravity  {:.3}; {:.4} / {:.4}; ×{:.3}",
            m.joint_limit_margin_min,
            m.manipulability_final[0],
            m.manipulability_final[1],
            m.gravity_effort_ratio
        )
    }
}

/// `scenario` with the optimum as its start: q_init of both arms and their joint stiffness.
pub fn as_start(scenario: &Scenario, opt: &PostureOptimum) -> Result<String> {
    let text = std::fs::read_to_string(&scenario.path).map_err(|cause| Error::Io {
        path: scenario.path.clone(),
        what: "cannot read",
        cause,
    })?;
    let mut t: toml::Table = toml::from_str(&text).map_err(|e| Error::Parse {
        path: scenario.path.clone(),
        message: e.to_string(),
    })?;
    // The URDFs and packages by absolute paths: the new file may live anywhere.
    scenario.make_paths_absolute(&mut t);
    for (arm, q, k) in [
        ("arm_a", &opt.q_a, &opt.k_joint[..7]),
        ("arm_b", &opt.q_b, &opt.k_joint[7..]),
    ] {
        let table = t
            .entry(arm)
            .or_insert_with(|| toml::Value::Table(Default::default()))
            .as_table_mut()
            .ok_or_else(|| Error::Parse {
                path: scenario.path.clone(),
                message: format!("{arm} is not a table"),
            })?;
        table.insert(
            "q_init".into(),
            toml::Value::Array(q.iter().map(|v| toml::Value::Float(*v)).collect()),
        );
        table.insert(
            "joint_stiffness".into(),
            toml::Value::Array(k.iter().map(|v| toml::Value::Float(*v)).collect()),
        );
    }
    toml::to_string(&t).map_err(|e| Error::Parse {
        path: scenario.path.clone(),
        message: e.to_string(),
    })
}
