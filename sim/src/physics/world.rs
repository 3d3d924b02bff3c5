//! Building and stepping the rapier world of the dual-arm cell.

use std::path::Path;

use cdsim_controller::controller::ControlOutput;
use cdsim_controller::{ARM_DOF, CELL_DOF, CellVector, DualArmCell};
use nalgebra::{Isometry3, Vector3};
use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};
use serde::{Deserialize, Serialize};

use super::scene::{self, HoleSpec, PegSpec};
use super::sensor::{self, ContactSample, Wrench};
use super::{from_pose, to_pose};
use crate::run::Plant;

/// `[physics]`: integration and contact settings. The defaults hold the 0.2 mm radial clearance of
/// the default peg (tested in `tests/physics.rs`).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhysicsSpec {
    /// Physics steps per control tick (each with one solver iteration).
    pub substeps: usize,
    /// Damping ratio ζ of the joint impedance (the paper's D_i). A negative value is accepted
    /// and is unstable on purpose: it exists to exercise the divergence handling.
    pub damping_ratio: f64,
    /// Friction coefficient of peg and hole (μ).
    pub friction: f64,
    /// Contact prediction distance, m (rapier's default 2 cm is far too coarse here).
    pub prediction_distance: f64,
    /// Penetration the solver leaves uncorrected, m.
    pub allowed_penetration: f64,
    /// Natural frequency of contact softness, Hz.
    pub contact_frequency_hz: f64,
    /// Damping ratio of contact softness.
    pub contact_damping_ratio: f64,
    /// Joint speed above which the simulation counts as diverged, rad/s.
    pub max_joint_speed: f64,
}

impl Default for PhysicsSpec {
    fn default() -> Self {
        Self {
            substeps: 4,
            damping_ratio: 0.7,
            friction: 0.4,
            prediction_distance: 0.002,
            allowed_penetration: 5e-5,
            contact_frequency_hz: 240.0,
            contact_damping_ratio: 1.0,
            max_joint_speed: 20.0,
        }
    }
}

impl PhysicsSpec {
    /// Rejects non-finite or out-of-range settings, naming the field.
    pub fn check(&self) -> cdsim_controller::Result<()> {
        use cdsim_controller::validate;
        validate::finite("physics.damping_ratio", &[self.damping_ratio])?;
        validate::positive(
            "physics",
            &[
                self.prediction_distance,
                self.allowed_penetration,
                self.contact_frequency_hz,
                self.contact_damping_ratio,
                self.max_joint_speed,
            ],
        )
        .map_err(|e| cdsim_controller::Error::Invalid {
            field: "physics".into(),
            message: format!(
                "prediction_distance, allowed_penetration, contact_frequency_hz, contact_damping_ratio and max_joint_speed must be finite and > 0 ({e})"
            ),
        })?;
        if self.substeps == 0 || self.substeps > 100 {
            return Err(cdsim_controller::Error::Invalid {
                field: "physics.substeps".into(),
                message: format!("{} is not in 1..=100", self.substeps),
            });
        }
        if !(self.friction >= 0.0 && self.friction.is_finite()) {
            return Err(cdsim_controller::Error::Invalid {
                field: "physics.friction".into(),
                message: format!("{} must be finite and ≥ 0", self.friction),
            });
        }
        Ok(())
    }
}

/// Rapier handles of one arm.
#[derive(Clone, Debug)]
pub struct ArmHandles {
    /// Index of the arm's multibody.
    pub multibody: MultibodyIndex,
    /// Multibody link id of the child link of each revolute joint (controller order).
    pub links: [usize; ARM_DOF],
    /// Generalised-coordinate index of each revolute joint.
    pub dofs: [usize; ARM_DOF],
    /// Every rigid body of the arm, with its URDF link name.
    pub bodies: Vec<(String, RigidBodyHandle)>,
    /// The flange body.
    pub flange: RigidBodyHandle,
}

/// The rapier world of the cell and where everything is in it.
pub struct CellWorld {
    pub world: PhysicsWorld,
    pub arms: [ArmHandles; 2],
    pub peg: ColliderHandle,
    pub block: Vec<ColliderHandle>,
    pub spec: PhysicsSpec,
    pub peg_spec: PegSpec,
    pub hole_spec: HoleSpec,
    pub hole_axis: usize,
    pub t_flange_obj: Isometry3<f64>,
    pub t_flange_tool: Isometry3<f64>,
    /// Physics steps taken.
    pub steps: u64,
}

/// Why the world could not be built.
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    #[error("{path}: cannot load URDF for the physics: {message}")]
    Urdf { path: String, message: String },
    #[error("{0}")]
    Geometry(String),
}

fn load_arm(
    world: &mut PhysicsWorld,
    robot: &urdf_rs::Robot,
    urdf_path: &Path,
    t_world_base: &Isometry3<f64>,
    cell_chain: &cdsim_controller::SerialChain,
    q0: &[f64],
) -> Result<ArmHandles, WorldError> {
    let options = UrdfLoaderOptions {
        make_roots_fixed: true,
        shift: to_pose(t_world_base),
        squeeze_empty_fixed_links: false,
        // The controller moves the springs' rest angles every tick: an arm must never sleep.
        rigid_body_blueprint: RigidBodyBuilder::dynamic().can_sleep(false),
        ..Default::default()
    };
    let loaded =
        UrdfRobot::from_robot(robot, options, urdf_path.parent().unwrap_or(Path::new(".")));
    let handles = loaded.insert_using_multibody_joints(
        &mut world.bodies,
        &mut world.colliders,
        &mut world.multibody_joints,
        UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
    );
    let bodies: Vec<(String, RigidBodyHandle)> = robot
        .links
        .iter()
        .zip(&handles.links)
        .map(|(l, h)| (l.name.clone(), h.body))
        .collect();
    let body_of = |link: &str| {
        bodies
            .iter()
            .find(|(n, _)| n == link)
            .map(|(_, h)| *h)
            .ok_or_else(|| WorldError::Urdf {
                path: urdf_path.display().to_string(),
                message: format!("link `{link}` has no rigid body"),
            })
    };
    let flange = body_of(&cell_chain.tip_link)?;
    // Exact gravity compensation: no arm body feels gravity.
    for (_, h) in &bodies {
        world.bodies[*h].set_gravity_scale(0.0, true);
    }
    let link_id = |world: &PhysicsWorld, body: RigidBodyHandle| {
        world.multibody_joints.rigid_body_link(body).copied()
    };
    let Some(root) = link_id(world, flange) else {
        return Err(WorldError::Urdf {
            path: urdf_path.display().to_string(),
            message: "the flange is not part of a multibody".into(),
        });
    };
    let mut links = [0; ARM_DOF];
    for (i, joint) in cell_chain.joints.iter().enumerate() {
        let child = robot
            .joints
            .iter()
            .find(|j| j.name == joint.name)
            .map(|j| j.child.link.clone())
            .unwrap_or_default();
        let id = link_id(world, body_of(&child)?).ok_or_else(|| WorldError::Urdf {
            path: urdf_path.display().to_string(),
            message: format!("joint `{}` is not a multibody joint", joint.name),
        })?;
        links[i] = id.id;
    }
    let (bodies_set, mbs) = (&mut world.bodies, &mut world.multibody_joints);
    let mb = mbs
        .get_multibody_mut(root.multibody)
        .expect("the multibody of a link exists");
    // The first forward kinematics collapses the fixed root's free DoFs.
    mb.forward_kinematics(bodies_set, true);
    let dofs: [usize; ARM_DOF] = std::array::from_fn(|i| {
        mb.link(links[i])
            .expect("link id from rapier")
            .assembly_id()
    });
    let mut disp = vec![0.0; mb.ndofs()];
    for i in 0..ARM_DOF {
        disp[dofs[i]] = q0[i] as Real;
    }
    mb.apply_displacements(&disp);
    mb.forward_kinematics(bodies_set, true);
    mb.update_rigid_bodies(bodies_set, true);
    // Replace rapier's default 0.1 damping: the impedance sets it every tick.
    mb.damping_mut().fill(0.0);
    Ok(ArmHandles {
        multibody: root.multibody,
        links,
        dofs,
        bodies,
        flange,
    })
}

impl CellWorld {
    /// Builds the world: both arms at `q0`, the block on arm A's flange, the peg on arm B's.
    pub fn new(
        urdf_path: &Path,
        cell: &DualArmCell,
        q0: &CellVector,
        spec: &PhysicsSpec,
        peg: &PegSpec,
        hole: &HoleSpec,
        hole_axis: usize,
    ) -> Result<Self, WorldError> {
        if hole.clearance.is_nan() || hole.clearance <= 0.0 {
            return Err(WorldError::Geometry(format!(
                "hole.clearance = {} m: the peg cannot fit (it must be > 0)",
                hole.clearance
            )));
        }
        if !(peg.diameter > 0.0 && peg.length > 0.0 && hole.depth > 0.0 && hole.segments >= 8) {
            return Err(WorldError::Geometry(
                "peg.diameter, peg.length and hole.depth must be > 0 and hole.segments ≥ 8".into(),
            ));
        }
        if scene::hole_radius(peg, hole) >= 0.5 * hole.block_width - 0.002 {
            return Err(WorldError::Geometry(format!(
                "hole.block_width = {} m leaves no wall around a {:.4} m hole",
                hole.block_width,
                2.0 * scene::hole_radius(peg, hole)
            )));
        }
        if hole.chamfer < 0.0 || hole.chamfer >= hole.depth {
            return Err(WorldError::Geometry(format!(
                "hole.chamfer = {} m must be in [0, depth)",
                hole.chamfer
            )));
        }
        let robot = urdf_rs::read_file(urdf_path).map_err(|e| WorldError::Urdf {
            path: urdf_path.display().to_string(),
            message: e.to_string(),
        })?;
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, 0.0, -9.81);
        let ip = &mut world.integration_parameters;
        ip.num_solver_iterations = 1;
        ip.contact_recycling = false;
        ip.contact_clustering = false;
        ip.normalized_prediction_distance = spec.prediction_distance as Real;
        ip.normalized_allowed_linear_error = spec.allowed_penetration as Real;
        ip.contact_softness.natural_frequency = spec.contact_frequency_hz as Real;
        ip.contact_softness.damping_ratio = spec.contact_damping_ratio as Real;
        ip.static_contact_softness.natural_frequency = 2.0 * spec.contact_frequency_hz as Real;
        ip.static_contact_softness.damping_ratio = spec.contact_damping_ratio as Real;

        let qa: Vec<f64> = q0.iter().take(ARM_DOF).copied().collect();
        let qb: Vec<f64> = q0.iter().skip(ARM_DOF).copied().collect();
        let arm_a = load_arm(
            &mut world,
            &robot,
            urdf_path,
            &cell.t_world_base_a,
            &cell.arm_a,
            &qa,
        )?;
        let arm_b = load_arm(
            &mut world,
            &robot,
            urdf_path,
            &cell.t_world_base_b,
            &cell.arm_b,
            &qb,
        )?;

        let mut block = Vec::new();
        for piece in scene::hole_pieces(peg, hole, hole_axis) {
            let h = piece.half_extents;
            let c = ColliderBuilder::cuboid(h.x as Real, h.y as Real, h.z as Real)
                .position(to_pose(&(cell.t_flange_obj * piece.pose)))
                .density(hole.density as Real)
                .friction(spec.friction as Real)
                .build();
            block.push(
                world
                    .colliders
                    .insert_with_parent(c, arm_a.flange, &mut world.bodies),
            );
        }
        // The peg is a capsule (a cylinder with a hemispherical tip of the peg's radius): parry's
        // polyhedral contacts (rapier's cylinder, or a convex prism) against the hole's cuboids
        // report millimetre penetrations where the exact distance is positive (measured: −2.8 mm
        // reported, +2.3 mm true, at the mouth), which jams every insertion; capsule–cuboid contacts
        // have their own exact generator.
        let r = 0.5 * peg.diameter;
        let peg_collider = ColliderBuilder::capsule_z((0.5 * peg.length - r) as Real, r as Real)
            .position(to_pose(
                &(cell.t_flange_tool * nalgebra::Translation3::new(0.0, 0.0, -0.5 * peg.length)),
            ))
            .density(peg.density as Real)
            .friction(spec.friction as Real)
            .build();
        let peg_handle =
            world
                .colliders
                .insert_with_parent(peg_collider, arm_b.flange, &mut world.bodies);
        for arm in [&arm_a, &arm_b] {
            let mb = world
                .multibody_joints
                .get_multibody_mut(arm.multibody)
                .unwrap();
            mb.forward_kinematics(&world.bodies, true);
            mb.update_rigid_bodies(&mut world.bodies, true);
        }
        let mut out = Self {
            world,
            arms: [arm_a, arm_b],
            peg: peg_handle,
            block,
            spec: spec.clone(),
            peg_spec: peg.clone(),
            hole_spec: hole.clone(),
            hole_axis,
            t_flange_obj: cell.t_flange_obj,
            t_flange_tool: cell.t_flange_tool,
            steps: 0,
        };
        let k = CellVector::repeat(100.0);
        out.set_impedance(q0, &k);
        Ok(out)
    }

    /// Fails when any two bodies of different arms (peg and block included) overlap by more than
    /// 0.1 mm at the current poses. Takes one physics step of 1 µs to fill the narrow phase
    /// (rapier's stand-alone collision pass would keep the bodies out of the simulation islands).
    pub fn check_start_collisions(&mut self) -> Result<(), WorldError> {
        let dt = self.world.integration_parameters.dt;
        self.world.integration_parameters.dt = 1e-6;
        self.world.step();
        self.world.integration_parameters.dt = dt;
        let arm_of = |c: ColliderHandle| {
            let body = self.world.colliders[c].parent();
            self.arms
                .iter()
                .position(|a| a.bodies.iter().any(|(_, h)| Some(*h) == body))
        };
        for pair in self.world.narrow_phase.contact_pairs() {
            // Within one arm only adjacent links touch, by design, and those never collide.
            if arm_of(pair.collider1) == arm_of(pair.collider2) {
                continue;
            }
            for m in pair.solver_manifolds() {
                if let Some(p) = m.points.iter().find(|p| (p.dist as f64) < -1e-4) {
                    let name = |c: ColliderHandle| {
                        let body = self.world.colliders[c].parent();
                        self.arms
                            .iter()
                            .flat_map(|a| a.bodies.iter())
                            .find(|(_, h)| Some(*h) == body)
                            .map_or("?".to_string(), |(n, _)| n.clone())
                    };
                    return Err(WorldError::Geometry(format!(
                        "the start pose is in collision: `{}` and `{}` overlap by {:.2} mm",
                        name(pair.collider1),
                        name(pair.collider2),
                        -1e3 * p.dist as f64
                    )));
                }
            }
        }
        Ok(())
    }

    fn multibody(&self, arm: usize) -> &Multibody {
        self.world
            .multibody_joints
            .get_multibody(self.arms[arm].multibody)
            .expect("arm multibody")
    }

    /// Measured joint angles `[q_A; q_B]` (rad).
    pub fn joint_angles(&self) -> CellVector {
        let mut q = CellVector::zeros();
        for arm in 0..2 {
            let mb = self.multibody(arm);
            for i in 0..ARM_DOF {
                let link = mb.link(self.arms[arm].links[i]).expect("link");
                q[arm * ARM_DOF + i] = link.joint().coords()[3] as f64;
            }
        }
        q
    }

    /// Measured joint velocities (rad/s).
    pub fn joint_velocities(&self) -> CellVector {
        let mut v = CellVector::zeros();
        for arm in 0..2 {
            let mb = self.multibody(arm);
            let gv = mb.generalized_velocity();
            for i in 0..ARM_DOF {
                v[arm * ARM_DOF + i] = gv[self.arms[arm].dofs[i]] as f64;
            }
        }
        v
    }

    /// Diagonal m_ii(q) of each arm's joint-space inertia (kg·m²), from rapier's link Jacobians:
    /// M = Σ_links J_vᵀ m J_v + J_ωᵀ I J_ω.
    pub fn joint_inertia_diagonal(&self) -> CellVector {
        let mut m = CellVector::zeros();
        for arm in 0..2 {
            let mb = self.multibody(arm);
            for link in mb.links() {
                let rb = &self.world.bodies[link.rigid_body_handle()];
                let mass = rb.mass() as f64;
                let rot = rb.position().rotation;
                let i_local = rb
                    .mass_properties()
                    .local_mprops
                    .reconstruct_inertia_matrix();
                let r = glam_mat(rot);
                let i_world = r * mat3(i_local) * r.transpose();
                let j = mb.body_jacobian(link.link_id());
                for i in 0..ARM_DOF {
                    let c = self.arms[arm].dofs[i];
                    if c >= j.ncols() {
                        continue;
                    }
                    let jv = Vector3::new(j[(0, c)] as f64, j[(1, c)] as f64, j[(2, c)] as f64);
                    let jw = Vector3::new(j[(3, c)] as f64, j[(4, c)] as f64, j[(5, c)] as f64);
                    m[arm * ARM_DOF + i] += mass * jv.norm_squared() + jw.dot(&(i_world * jw));
                }
            }
        }
        m
    }

    /// KUKA's joint impedance: each joint a spring of stiffness k_i towards `q_rest`, damping
    /// d_i = 2ζ√(k_i m_ii(q)).
    pub fn set_impedance(&mut self, q_rest: &CellVector, k: &CellVector) {
        self.set_impedance_with_velocity(q_rest, &CellVector::zeros(), k);
    }

    /// As [`Self::set_impedance`], with the damping acting on the error to the commanded joint
    /// velocity, τ = k(q_cmd − q) + d(q̇_cmd − q̇): rapier's damping acts on q̇ alone, so the rest
    /// angle is led by (d/k)·q̇_cmd. Without it a joint moving at 1 rad/s lags by 2ζ√(m/k)·q̇,
    /// centimetres at the flange for the soft springs CDS likes.
    pub fn set_impedance_with_velocity(
        &mut self,
        q_rest: &CellVector,
        qdot: &CellVector,
        k: &CellVector,
    ) {
        let m = self.joint_inertia_diagonal();
        let zeta = self.spec.damping_ratio;
        for arm in 0..2 {
            let handles = self.arms[arm].clone();
            let mb = self
                .world
                .multibody_joints
                .get_multibody_mut(handles.multibody)
                .expect("arm multibody");
            for i in 0..ARM_DOF {
                let j = arm * ARM_DOF + i;
                let d = 2.0 * zeta * (k[j] * m[j]).sqrt();
                let rest = q_rest[j] + d / k[j] * qdot[j];
                mb.link_mut(handles.links[i])
                    .expect("link")
                    .joint
                    .set_spring(3, k[j] as Real, rest as Real);
                mb.damping_mut()[handles.dofs[i]] = d as Real;
            }
        }
    }

    /// Pose of an arm's flange in the world.
    pub fn flange_pose(&self, arm: usize) -> Isometry3<f64> {
        from_pose(self.world.bodies[self.arms[arm].flange].position())
    }

    /// Σ_obj and Σ_T in the world, as the simulator has them.
    pub fn object_and_tool(&self) -> (Isometry3<f64>, Isometry3<f64>) {
        (
            self.flange_pose(0) * self.t_flange_obj,
            self.flange_pose(1) * self.t_flange_tool,
        )
    }

    /// Advances the world by `dt` in `spec.substeps` steps. Returns the F/T wrench averaged over
    /// the substeps and the contacts of the last substep; a NaN or a joint faster than
    /// `spec.max_joint_speed` is reported as divergence.
    pub fn advance(&mut self, dt: f64) -> Result<(Wrench, Vec<ContactSample>), String> {
        let n = self.spec.substeps.max(1);
        let h = dt / n as f64;
        self.world.integration_parameters.dt = h as Real;
        let mut wrench = Wrench::default();
        let mut contacts = Vec::new();
        for _ in 0..n {
            self.world.step();
            self.steps += 1;
            let (w, c) = sensor::peg_contacts(self, h);
            wrench.force += w.force / n as f64;
            wrench.torque += w.torque / n as f64;
            wrench.force_world += w.force_world / n as f64;
            contacts = c;
        }
        let q = self.joint_angles();
        let v = self.joint_velocities();
        if let Some(i) = (0..CELL_DOF).find(|&i| !q[i].is_finite() || !v[i].is_finite()) {
            return Err(format!("the simulation diverged: joint {i} is not finite"));
        }
        if let Some(i) = (0..CELL_DOF).find(|&i| v[i].abs() > self.spec.max_joint_speed) {
            return Err(format!(
                "the simulation diverged: joint {i} moves at {:.1} rad/s (limit {:.1})",
                v[i], self.spec.max_joint_speed
            ));
        }
        Ok((wrench, contacts))
    }
}

fn glam_mat(q: Rotation) -> nalgebra::Matrix3<f64> {
    let m = glamx::Mat3::from_quat(q);
    mat3(m)
}

fn mat3(m: glamx::Mat3) -> nalgebra::Matrix3<f64> {
    let c = m.to_cols_array();
    nalgebra::Matrix3::from_column_slice(&c.map(|v| v as f64))
}

/// The physics plant of the closed loop: commands become spring rest angles and stiffnesses.
pub struct PhysicsPlant {
    pub world: CellWorld,
    /// F/T wrench of the last tick (sensor frame).
    pub last_wrench: Wrench,
    /// Contacts of the last tick.
    pub last_contacts: Vec<ContactSample>,
}

impl Plant for PhysicsPlant {
    fn name(&self) -> &'static str {
        "physics"
    }

    fn measure(&self) -> CellVector {
        self.world.joint_angles()
    }

    fn advance(&mut self, cmd: &ControlOutput, dt: f64) -> Result<(), String> {
        self.world
            .set_impedance_with_velocity(&cmd.q_cmd, &cmd.qdot_cmd, &cmd.k_joint);
        let (w, c) = self.world.advance(dt)?;
        self.last_wrench = w;
        self.last_contacts = c;
        Ok(())
    }
}
