//! Rerun recordings (`.rrd`, headless): the scene, the desired and realised stiffness ellipsoids
//! and their plane projections, contact forces, the F/T wrench, metrics and events, with a
//! blueprint that lays them out. Timelines: `sim_time` (duration) and `step` (sequence).
//!
//! Entity tree (all poses in the world frame, z up):
//! - `world/arm_a/<link>`, `world/arm_b/<link>`: link transforms; `…/<link>/geom_<i>`: collision
//!   primitives (static)
//! - `world/object` (Σ_obj) with `axes` and `block`; `world/tool` (Σ_T) with `axes` and `peg`
//! - `world/stiffness/desired` (red), `world/stiffness/realised` (dark): translational stiffness
//!   ellipsoids at the tool, semi-axes = eigenvalues × [`RecorderOptions::ellipsoid_scale`]
//! - `world/contacts`: contact forces on the peg × [`RecorderOptions::force_scale`]; `world/ft`:
//!   the F/T force at the sensor
//! - `ellipses/{xy,xz,yz}/{desired,realised}`: the paper's projected ellipses (2D, Σ_obj plane
//!   axes, same scale); `ellipses/<plane>/<which>/{alpha_max,alpha_min,phi}`: their scalars
//! - `metrics/…` (e_K, k_cms1, k_cms2, depth, relative errors, object drift, joint angles and
//!   stiffnesses), `forces/…` (F/T components, total normal, lateral and axial force)
//! - `events`: text log (first contact, insertion complete, joint limit, warnings, errors)

use std::path::Path;

use cdsim_controller::controller::ControlOutput;
use cdsim_controller::stiffness::ellipse::{Plane, plane_ellipse};
use cdsim_controller::{ARM_DOF, DualArmCell, Matrix6};
use nalgebra::{Isometry3, Matrix3, Rotation3, UnitQuaternion, Vector3};
use rerun::{RecordingStream, RecordingStreamBuilder};

use crate::physics::PhysicsPlant;
use crate::physics::metrics::tip_state;
use crate::physics::scene;

/// Logging rates and drawing scales.
#[derive(Clone, Copy, Debug)]
pub struct RecorderOptions {
    /// Rate of poses, ellipsoids and metrics (Hz).
    pub rate_hz: f64,
    /// Log contacts and forces every control tick instead of at `rate_hz`.
    pub forces_every_step: bool,
    /// Metres of ellipsoid semi-axis per N/m of stiffness (1e-4: 1000 N/m is 0.1 m).
    pub ellipsoid_scale: f64,
    /// Metres of arrow per newton (0.01: 10 N is 0.1 m).
    pub force_scale: f64,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        Self {
            rate_hz: 100.0,
            forces_every_step: false,
            ellipsoid_scale: 1e-4,
            force_scale: 0.01,
        }
    }
}

const RED: [u8; 4] = [230, 40, 40, 255];
const DARK: [u8; 4] = [30, 30, 30, 255];

fn quat(r: &UnitQuaternion<f64>) -> rerun::Quaternion {
    let q = r.cast::<f32>();
    rerun::Quaternion::from_xyzw([q.i, q.j, q.k, q.w])
}

fn v3(v: &Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

fn transform(t: &Isometry3<f64>) -> rerun::Transform3D {
    rerun::Transform3D::from_translation_rotation(v3(&t.translation.vector), quat(&t.rotation))
}

/// Eigen-decomposition of a translational stiffness as ellipsoid half sizes and orientation.
pub fn ellipsoid_axes(k_trans: &Matrix3<f64>, scale: f64) -> (Vector3<f64>, UnitQuaternion<f64>) {
    let eig = k_trans.symmetric_eigen();
    let mut v = eig.eigenvectors;
    if v.determinant() < 0.0 {
        let c = -v.column(2);
        v.set_column(2, &c);
    }
    let r = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(v));
    (eig.eigenvalues.map(|e| e.max(0.0) * scale), r)
}

/// What the recorder needs from the plant at one tick.
pub struct SceneState<'a> {
    pub links: Vec<(usize, String, Isometry3<f64>)>,
    pub t_world_obj: Isometry3<f64>,
    pub t_world_tool: Isometry3<f64>,
    pub physics: Option<&'a PhysicsPlant>,
}

impl<'a> SceneState<'a> {
    /// From the simulator's bodies.
    pub fn from_physics(plant: &'a PhysicsPlant) -> Self {
        let w = &plant.world;
        let mut links = Vec::new();
        for (arm, handles) in w.arms.iter().enumerate() {
            for (name, h) in &handles.bodies {
                links.push((
                    arm,
                    name.clone(),
                    crate::physics::from_pose(w.world.bodies[*h].position()),
                ));
            }
        }
        let (t_world_obj, t_world_tool) = w.object_and_tool();
        Self {
            links,
            t_world_obj,
            t_world_tool,
            physics: Some(plant),
        }
    }

    /// From the controller's kinematics at `q` (kinematic plant).
    pub fn from_kinematics(cell: &DualArmCell, q: &cdsim_controller::CellVector) -> Self {
        let (qa, qb) = cdsim_controller::dual_arm::split(q);
        let mut links = Vec::new();
        for (arm, chain, base, qq) in [
            (0, &cell.arm_a, &cell.t_world_base_a, qa),
            (1, &cell.arm_b, &cell.t_world_base_b, qb),
        ] {
            for (name, t) in chain.link_poses(&qq) {
                links.push((arm, name, base * t));
            }
        }
        let s = cell.state(q);
        Self {
            links,
            t_world_obj: s.t_world_obj,
            t_world_tool: s.t_world_tool,
            physics: None,
        }
    }
}

/// Scalar series buffered and sent as columns (one `send_columns` per series and flush instead of
/// one `log` per value: logging every scalar row by row cost more than the physics).
#[derive(Default)]
struct SeriesBuffer {
    series: std::collections::BTreeMap<String, Series>,
    rows: usize,
}

#[derive(Default)]
struct Series {
    steps: Vec<i64>,
    times: Vec<f64>,
    width: usize,
    values: Vec<f64>,
}

impl SeriesBuffer {
    fn push(&mut self, path: &str, step: u64, t: f64, values: &[f64]) {
        let s = match self.series.get_mut(path) {
            Some(s) => s,
            None => self.series.entry(path.to_owned()).or_default(),
        };
        s.steps.push(step as i64);
        s.times.push(t);
        s.width = values.len();
        s.values.extend_from_slice(values);
        self.rows += 1;
    }

    fn flush(&mut self, rec: &RecordingStream) -> anyhow::Result<()> {
        for (path, s) in std::mem::take(&mut self.series) {
            if s.steps.is_empty() {
                continue;
            }
            let n = s.steps.len();
            let steps = rerun::TimeColumn::new_sequence("step", s.steps);
            let times = rerun::TimeColumn::new_duration_secs("sim_time", s.times);
            let cols = rerun::Scalars::new(s.values).columns(std::iter::repeat_n(s.width, n))?;
            rec.send_columns(path.as_str(), [steps, times], cols)?;
        }
        self.rows = 0;
        Ok(())
    }
}

/// Poses buffered the same way (Transform3D columns).
#[derive(Default)]
struct PoseBuffer {
    poses: std::collections::BTreeMap<String, PoseSeries>,
}

/// Steps, times, translations and rotations of one entity.
type PoseSeries = (Vec<i64>, Vec<f64>, Vec<[f32; 3]>, Vec<rerun::Quaternion>);

impl PoseBuffer {
    fn push(&mut self, path: &str, step: u64, t: f64, pose: &Isometry3<f64>) {
        let e = match self.poses.get_mut(path) {
            Some(e) => e,
            None => self.poses.entry(path.to_owned()).or_default(),
        };
        e.0.push(step as i64);
        e.1.push(t);
        e.2.push(v3(&pose.translation.vector));
        e.3.push(quat(&pose.rotation));
    }

    fn flush(&mut self, rec: &RecordingStream) -> anyhow::Result<()> {
        for (path, (steps, times, tr, q)) in std::mem::take(&mut self.poses) {
            let cols = rerun::Transform3D::update_fields()
                .with_many_translation(tr)
                .with_many_quaternion(q)
                .columns_of_unit_batches()?;
            rec.send_columns(
                path.as_str(),
                [
                    rerun::TimeColumn::new_sequence("step", steps),
                    rerun::TimeColumn::new_duration_secs("sim_time", times),
                ],
                cols,
            )?;
        }
        Ok(())
    }
}

/// Rows of one entity's shapes: a batch of `lengths[i]` items per row.
struct Rows<T> {
    steps: Vec<i64>,
    times: Vec<f64>,
    items: Vec<T>,
    lengths: Vec<usize>,
}

impl<T> Default for Rows<T> {
    fn default() -> Self {
        Self {
            steps: Vec::new(),
            times: Vec::new(),
            items: Vec::new(),
            lengths: Vec::new(),
        }
    }
}

impl<T> Rows<T> {
    fn push(&mut self, now: (u64, f64), items: impl IntoIterator<Item = T>) {
        let before = self.items.len();
        self.items.extend(items);
        self.steps.push(now.0 as i64);
        self.times.push(now.1);
        self.lengths.push(self.items.len() - before);
    }

    fn take_index(&mut self) -> Option<([rerun::TimeColumn; 2], Vec<usize>, Vec<T>)> {
        if self.steps.is_empty() {
            return None;
        }
        let r = std::mem::take(self);
        Some((
            [
                rerun::TimeColumn::new_sequence("step", r.steps),
                rerun::TimeColumn::new_duration_secs("sim_time", r.times),
            ],
            r.lengths,
            r.items,
        ))
    }
}

/// One ellipsoid: centre, half sizes, rotation.
type EllipsoidRow = ([f32; 3], [f32; 3], rerun::Quaternion);
/// One arrow: origin, vector.
type ArrowRow = ([f32; 3], [f32; 3]);
type ByPath<T> = std::collections::BTreeMap<&'static str, Rows<T>>;

/// The per-tick shapes, buffered as columns like the scalars.
#[derive(Default)]
struct ShapeBuffers {
    /// (entity, centre, half sizes, rotation) of the two ellipsoids.
    ellipsoids: ByPath<EllipsoidRow>,
    /// Realised plane ellipses, one strip per row.
    strips: std::collections::BTreeMap<String, Rows<Vec<[f32; 2]>>>,
    /// Arrows (origin, vector): contacts and the F/T force.
    arrows: ByPath<ArrowRow>,
}

impl ShapeBuffers {
    fn flush(&mut self, rec: &RecordingStream) -> anyhow::Result<()> {
        for (path, rows) in self.ellipsoids.iter_mut() {
            if let Some((index, lengths, items)) = rows.take_index() {
                let cols = rerun::Ellipsoids3D::update_fields()
                    .with_centers(items.iter().map(|i| i.0))
                    .with_half_sizes(items.iter().map(|i| i.1))
                    .with_quaternions(items.iter().map(|i| i.2))
                    .columns(lengths)?;
                rec.send_columns(*path, index, cols)?;
            }
        }
        for (path, rows) in self.strips.iter_mut() {
            if let Some((index, lengths, items)) = rows.take_index() {
                let cols = rerun::LineStrips2D::update_fields()
                    .with_strips(items)
                    .columns(lengths)?;
                rec.send_columns(path.as_str(), index, cols)?;
            }
        }
        for (path, rows) in self.arrows.iter_mut() {
            if let Some((index, lengths, items)) = rows.take_index() {
                let cols = rerun::Arrows3D::update_fields()
                    .with_origins(items.iter().map(|i| i.0))
                    .with_vectors(items.iter().map(|i| i.1))
                    .columns(lengths)?;
                rec.send_columns(*path, index, cols)?;
            }
        }
        Ok(())
    }
}

/// Writes one run's recording.
pub struct Recorder {
    shapes: ShapeBuffers,
    rec: RecordingStream,
    series: SeriesBuffer,
    poses: PoseBuffer,
    now: (u64, f64),
    opts: RecorderOptions,
    every: u64,
    k_des: Matrix6,
    saw_contact: bool,
    logged_desired: bool,
    saw_insert: bool,
    saw_limit: bool,
    hole_depth: f64,
}

const ARM: [&str; 2] = ["arm_a", "arm_b"];

impl Recorder {
    /// Checks that `path` can be written (before any simulation), then opens the recording and
    /// logs the static scene and the blueprint.
    pub fn create(
        path: &Path,
        scenario: &crate::Scenario,
        control_rate_hz: f64,
        k_des: Matrix6,
        opts: RecorderOptions,
    ) -> anyhow::Result<Self> {
        let urdf_path = scenario.urdf_path();
        let urdf = &urdf_rs::read_file(&urdf_path)
            .map_err(|e| anyhow::anyhow!("{}: cannot read the URDF: {e}", urdf_path.display()))?;
        let (peg, hole) = (&scenario.spec.peg, &scenario.spec.hole);
        let hole_axis = scenario.spec.object.hole_axis.index();
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .map_err(|e| anyhow::anyhow!("cannot create {}: {e}", dir.display()))?;
        }
        std::fs::File::create(path)
            .map_err(|e| anyhow::anyhow!("cannot write the recording {}: {e}", path.display()))?;
        let rec = RecordingStreamBuilder::new("cdsim")
            .with_blueprint(blueprint())
            .save(path)?;
        rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
        for arm in ARM {
            for link in &urdf.links {
                for (i, c) in link.collision.iter().enumerate() {
                    let origin = Isometry3::from_parts(
                        nalgebra::Translation3::from(Vector3::from(c.origin.xyz.0)),
                        UnitQuaternion::from_euler_angles(
                            c.origin.rpy.0[0],
                            c.origin.rpy.0[1],
                            c.origin.rpy.0[2],
                        ),
                    );
                    let p = format!("world/{arm}/{}/geom_{i}", link.name);
                    let grey = [170, 170, 180, 255];
                    match &c.geometry {
                        urdf_rs::Geometry::Capsule { radius, length } => {
                            let t = origin * nalgebra::Translation3::new(0.0, 0.0, -0.5 * length);
                            rec.log_static(p.as_str(), &transform(&t))?;
                            rec.log_static(
                                p.as_str(),
                                &rerun::Capsules3D::from_lengths_and_radii(
                                    [*length as f32],
                                    [*radius as f32],
                                )
                                .with_colors([grey]),
                            )?;
                        }
                        urdf_rs::Geometry::Cylinder { radius, length } => {
                            rec.log_static(p.as_str(), &transform(&origin))?;
                            rec.log_static(
                                p.as_str(),
                                &rerun::Cylinders3D::from_lengths_and_radii(
                                    [*length as f32],
                                    [*radius as f32],
                                )
                                .with_colors([grey]),
                            )?;
                        }
                        urdf_rs::Geometry::Sphere { radius } => {
                            rec.log_static(p.as_str(), &transform(&origin))?;
                            rec.log_static(
                                p.as_str(),
                                &rerun::Ellipsoids3D::from_radii([*radius as f32])
                                    .with_colors([grey]),
                            )?;
                        }
                        urdf_rs::Geometry::Box { size } => {
                            rec.log_static(p.as_str(), &transform(&origin))?;
                            rec.log_static(
                                p.as_str(),
                                &rerun::Boxes3D::from_half_sizes([[
                                    size.0[0] as f32 / 2.0,
                                    size.0[1] as f32 / 2.0,
                                    size.0[2] as f32 / 2.0,
                                ]])
                                .with_colors([grey]),
                            )?;
                        }
                        urdf_rs::Geometry::Mesh { .. } => {}
                    }
                }
            }
        }
        let axes =
            rerun::Arrows3D::from_vectors([[0.03, 0.0, 0.0], [0.0, 0.03, 0.0], [0.0, 0.0, 0.03]])
                .with_colors([[255, 0, 0, 255], [0, 200, 0, 255], [0, 0, 255, 255]]);
        rec.log_static("world/object/axes", &axes)?;
        rec.log_static("world/tool/axes", &axes)?;
        let pieces = scene::hole_pieces(peg, hole, hole_axis);
        rec.log_static(
            "world/object/block",
            &rerun::Boxes3D::from_centers_and_half_sizes(
                pieces.iter().map(|p| v3(&p.pose.translation.vector)),
                pieces.iter().map(|p| v3(&p.half_extents)),
            )
            .with_quaternions(pieces.iter().map(|p| quat(&p.pose.rotation)))
            .with_colors([[180, 180, 200, 255]]),
        )?;
        let r = 0.5 * peg.diameter;
        rec.log_static(
            "world/tool/peg",
            &rerun::Capsules3D::from_lengths_and_radii([(peg.length - 2.0 * r) as f32], [r as f32])
                .with_translations([[0.0, 0.0, (-peg.length + r) as f32]])
                .with_colors([[120, 120, 140, 255]]),
        )?;
        // Colours are static; the shapes themselves are sent as columns.
        rec.log_static(
            "world/stiffness/desired",
            &rerun::Ellipsoids3D::update_fields().with_colors([RED]),
        )?;
        rec.log_static(
            "world/stiffness/realised",
            &rerun::Ellipsoids3D::update_fields().with_colors([DARK]),
        )?;
        for plane in Plane::ALL {
            rec.log_static(
                format!("ellipses/{}/realised", plane.name()),
                &rerun::LineStrips2D::update_fields().with_colors([DARK]),
            )?;
        }
        rec.log_static(
            "world/contacts",
            &rerun::Arrows3D::update_fields().with_colors([[255, 140, 0, 255]]),
        )?;
        rec.log_static(
            "world/ft",
            &rerun::Arrows3D::update_fields().with_colors([[0, 150, 255, 255]]),
        )?;
        let every = (control_rate_hz / opts.rate_hz).round().max(1.0) as u64;
        Ok(Self {
            rec,
            series: SeriesBuffer::default(),
            shapes: ShapeBuffers::default(),
            poses: PoseBuffer::default(),
            now: (0, 0.0),
            opts,
            every,
            k_des,
            saw_contact: false,
            logged_desired: false,
            saw_insert: false,
            saw_limit: false,
            hole_depth: hole.depth,
        })
    }

    /// A text event at time `t`.
    pub fn event(&self, step: u64, t: f64, level: &str, text: &str) {
        self.rec.set_time_sequence("step", step as i64);
        self.rec.set_duration_secs("sim_time", t);
        let _ = self
            .rec
            .log("events", &rerun::TextLog::new(text).with_level(level));
    }

    fn scalar(&mut self, path: &str, v: f64) -> rerun::RecordingStreamResult<()> {
        self.series.push(path, self.now.0, self.now.1, &[v]);
        Ok(())
    }

    fn scalars(&mut self, path: &str, v: &[f64]) {
        self.series.push(path, self.now.0, self.now.1, v);
    }

    /// Whether [`Self::tick`] logs anything at this step (so callers build the scene only then).
    pub fn wants(&self, step: u64) -> bool {
        self.opts.forces_every_step || step.is_multiple_of(self.every)
    }

    /// Logs one control tick (poses and metrics at the configured rate).
    pub fn tick(
        &mut self,
        step: u64,
        t: f64,
        out: &ControlOutput,
        scene: &SceneState,
    ) -> anyhow::Result<()> {
        let pose_tick = step.is_multiple_of(self.every);
        let force_tick = pose_tick || self.opts.forces_every_step;
        if !pose_tick && !force_tick {
            return Ok(());
        }
        self.rec.set_time_sequence("step", step as i64);
        self.rec.set_duration_secs("sim_time", t);
        self.now = (step, t);
        if pose_tick {
            self.poses(out, scene)?;
        }
        if self.series.rows > 20_000 {
            self.flush()?;
        }
        if force_tick {
            self.forces(step, t, scene)?;
        }
        if out.diagnostics.limit_active && !self.saw_limit {
            self.saw_limit = true;
            self.event(
                step,
                t,
                "WARN",
                "a joint limit shaped the null-space motion (limit avoidance active)",
            );
        }
        Ok(())
    }

    fn poses(&mut self, out: &ControlOutput, scene: &SceneState) -> anyhow::Result<()> {
        let rec = self.rec.clone();
        let (step, t) = self.now;
        for (arm, name, pose) in &scene.links {
            self.poses
                .push(&format!("world/{}/{name}", ARM[*arm]), step, t, pose);
        }
        self.poses.push("world/object", step, t, &scene.t_world_obj);
        self.poses.push("world/tool", step, t, &scene.t_world_tool);
        let d = &out.diagnostics;
        let centre = scene.t_world_tool.translation.vector;
        let k_des = self.k_des;
        // K_cd is constant in a scenario: the desired shapes are logged once, at the first tick
        // (their pose follows the tool, so the ellipsoid is logged with it at the poses' rate).
        let first = !self.logged_desired;
        self.logged_desired = true;
        for (name, k, color) in [("desired", &k_des, RED), ("realised", &d.k_c, DARK)] {
            let planes_too = name == "realised" || first;
            let kt: Matrix3<f64> = k.fixed_view::<3, 3>(0, 0).into_owned();
            let (half, r) = ellipsoid_axes(&kt, self.opts.ellipsoid_scale);
            let path = if name == "desired" {
                "world/stiffness/desired"
            } else {
                "world/stiffness/realised"
            };
            self.shapes.ellipsoids.entry(path).or_default().push(
                self.now,
                [(
                    v3(&centre),
                    v3(&half),
                    quat(&(scene.t_world_obj.rotation * r)),
                )],
            );
            for plane in Plane::ALL.into_iter().filter(|_| planes_too) {
                let e = plane_ellipse(k, plane);
                let base = format!("ellipses/{}/{name}", plane.name());
                // The axes follow from φ (plane_ellipse already did the SVD): major along φ,
                // minor perpendicular to it, as the singular vectors of a symmetric K_ij are.
                let s = self.opts.ellipsoid_scale;
                let umax = nalgebra::Vector2::new(e.phi.cos(), e.phi.sin());
                let umin = nalgebra::Vector2::new(-e.phi.sin(), e.phi.cos());
                let pts: Vec<[f32; 2]> = (0..=72)
                    .map(|n| {
                        let a = std::f64::consts::TAU * n as f64 / 72.0;
                        let p =
                            umax * (e.alpha_max * s * a.cos()) + umin * (e.alpha_min * s * a.sin());
                        [p.x as f32, p.y as f32]
                    })
                    .collect();
                // Desired dashed (every other segment), realised solid, as in the paper.
                let strips: Vec<Vec<[f32; 2]>> = if name == "desired" {
                    pts.windows(2).step_by(2).map(|w| w.to_vec()).collect()
                } else {
                    vec![pts]
                };
                if name == "desired" {
                    rec.log(
                        base.as_str(),
                        &rerun::LineStrips2D::new(strips).with_colors([color]),
                    )?;
                } else {
                    match self.shapes.strips.get_mut(&base) {
                        Some(rows) => rows.push(self.now, strips),
                        None => self
                            .shapes
                            .strips
                            .entry(base.clone())
                            .or_default()
                            .push(self.now, strips),
                    }
                }
                self.scalar(&format!("{base}/alpha_max"), e.alpha_max)?;
                self.scalar(&format!("{base}/alpha_min"), e.alpha_min)?;
                self.scalar(&format!("{base}/phi"), e.phi)?;
            }
        }
        self.scalar("metrics/e_K", d.e_k)?;
        self.scalar("metrics/k_cms1", out.k_cms[0])?;
        self.scalar("metrics/k_cms2", out.k_cms[1])?;
        self.scalar(
            "metrics/relative_error_m",
            d.measured_relative_error.fixed_rows::<3>(0).norm(),
        )?;
        self.scalar(
            "metrics/relative_error_rad",
            d.measured_relative_error.fixed_rows::<3>(3).norm(),
        )?;
        self.scalar("metrics/object_drift_m", d.object_error.norm())?;
        // One series per arm with 7 values: joints 1–7.
        self.scalars("metrics/q/arm_a", &out.q_cmd.as_slice()[..ARM_DOF]);
        self.scalars("metrics/q/arm_b", &out.q_cmd.as_slice()[ARM_DOF..]);
        self.scalars("metrics/k_joint/arm_a", &out.k_joint.as_slice()[..ARM_DOF]);
        self.scalars("metrics/k_joint/arm_b", &out.k_joint.as_slice()[ARM_DOF..]);
        Ok(())
    }

    fn forces(&mut self, step: u64, t: f64, scene: &SceneState) -> anyhow::Result<()> {
        let Some(plant) = scene.physics else {
            return Ok(());
        };
        let w = &plant.world;
        let tip = tip_state(w);
        self.scalar("metrics/depth_m", tip.depth)?;
        let s = self.opts.force_scale;
        let c = &plant.last_contacts;
        self.shapes
            .arrows
            .entry("world/contacts")
            .or_default()
            .push(
                self.now,
                c.iter().map(|c| (v3(&c.point), v3(&(c.force * s)))),
            );
        let wr = &plant.last_wrench;
        let sensor = crate::physics::sensor::sensor_pose(w);
        self.shapes.arrows.entry("world/ft").or_default().push(
            self.now,
            [(v3(&sensor.translation.vector), v3(&(wr.force_world * s)))],
        );
        self.scalars("forces/ft/force", wr.force.as_slice());
        self.scalars("forces/ft/torque", wr.torque.as_slice());
        let axis = w.object_and_tool().0.rotation * Vector3::ith(w.hole_axis, 1.0);
        let axial = wr.force_world.dot(&axis);
        let normal: f64 = c.iter().map(|c| c.force.dot(&c.normal).max(0.0)).sum();
        self.scalar("forces/total_normal_n", normal)?;
        self.scalar("forces/axial_n", axial)?;
        self.scalar("forces/lateral_n", (wr.force_world - axis * axial).norm())?;
        if !c.is_empty() && !self.saw_contact {
            self.saw_contact = true;
            self.event(step, t, "INFO", "first contact between peg and hole");
        }
        if tip.depth >= 0.95 * self.hole_depth && !self.saw_insert {
            self.saw_insert = true;
            self.event(
                step,
                t,
                "INFO",
                &format!("insertion complete: depth {:.2} mm", 1e3 * tip.depth),
            );
        }
        Ok(())
    }

    /// Flushes and closes the file (the footer is written when the stream is dropped).
    /// Logs the run's final stiffness state (the summary's `e_K_final` and `K_c_final`) at the
    /// step after the last tick, so the recording ends where the summary does.
    pub fn final_state(
        &mut self,
        step: u64,
        t: f64,
        e_k: f64,
        k_c: &Matrix6,
        t_world_obj: &Isometry3<f64>,
        t_world_tool: &Isometry3<f64>,
    ) -> anyhow::Result<()> {
        self.rec.set_time_sequence("step", step as i64);
        self.rec.set_duration_secs("sim_time", t);
        self.now = (step, t);
        self.scalar("metrics/e_K", e_k)?;
        let kt: Matrix3<f64> = k_c.fixed_view::<3, 3>(0, 0).into_owned();
        let (half, r) = ellipsoid_axes(&kt, self.opts.ellipsoid_scale);
        self.rec.log(
            "world/stiffness/realised",
            &rerun::Ellipsoids3D::from_centers_and_half_sizes(
                [v3(&t_world_tool.translation.vector)],
                [v3(&half)],
            )
            .with_quaternions([quat(&(t_world_obj.rotation * r))])
            .with_colors([DARK]),
        )?;
        Ok(())
    }

    /// Sends the buffered series and poses.
    pub fn flush(&mut self) -> anyhow::Result<()> {
        self.series.flush(&self.rec)?;
        self.poses.flush(&self.rec)?;
        self.shapes.flush(&self.rec)?;
        Ok(())
    }

    pub fn finish(mut self) -> anyhow::Result<()> {
        self.flush()?;
        self.rec.flush_blocking()?;
        drop(self.rec);
        Ok(())
    }
}

/// The layout: the 3D scene large on the left; on the right the three 2D ellipse views over the
/// time series (e_K and CMS like the paper's Fig. 6, forces, depth); the time panel on `sim_time`.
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
