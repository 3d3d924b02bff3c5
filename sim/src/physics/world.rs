//! The rapier world of the dual-arm cell: both arms, the block on arm A, the peg on arm B; the
//! joint impedance; stepping with the F/T sensor read at every substep.

use std::path::PathBuf;

use cdsim_controller::{ARM_DOF, CELL_DOF, CellVector, DualArmCell};
use nalgebra::{Isometry3, Translation3, Vector3};
use rapier3d::prelude::*;

use super::arm::{ArmHandles, load_arm, load_fixture};
use super::contacts::LoadPathContacts;
use super::groups::Role;
use super::sensor;
use super::shapes::{hole_colliders, peg_collider};
use super::units::{Units, mat3, rotation_matrix};
use crate::error::{Divergence, Error, Result};
use crate::interface::plant::{Collision, ContactReading};
use crate::scenario::PhysicsSpec;
use crate::scenario::loaded::Scenario;
use cdsim_controller::interface::JointCommand;

/// The rapier world of the cell and where everything is in it.
pub struct CellWorld {
    pub world: PhysicsWorld,
    pub arms: [ArmHandles; 2],
    /// The fixed links of the arms' URDFs that have colliders, with their link names.
    pub fixtures: Vec<(String, RigidBodyHandle)>,
    pub peg: ColliderHandle,
    pub block: Vec<ColliderHandle>,
    pub spec: PhysicsSpec,
    /// Peg length (m): the sensor face sits this far behind the tip.
    pub peg_length: f64,
    pub t_flange_obj: Isometry3<f64>,
    pub t_flange_tool: Isometry3<f64>,
    /// Physics steps taken.
    pub steps: u64,
    /// The world's units.
    pub units: Units,
    /// The scenario file, for messages.
    source: PathBuf,
    /// Which of the peg's contacts reach the solver.
    contacts: LoadPathContacts,
    /// The joint springs as last set (SI): what the joint torque sensors read against.
    drive: Drive,
}

/// Every joint's spring of the last command: τ = k(rest − q) − d q̇.
#[derive(Clone, Debug, Default)]
struct Drive {
    k: CellVector,
    rest: CellVector,
    d: CellVector,
}

/// The broad phase's fat-AABB skin (m): a moving collider is paired with those within twice
/// this (plus the prediction distance). rapier's default, 4 % of the length unit, is 40 mm in
/// the cell's millimetres: the peg was paired with all 97 pieces of the block 20 mm above it and
/// arm B's wrist and flange with 96 each once the peg was in, each pair filtered every step. At
/// 1 mm a link moving at 0.1 m/s updates its leaf every 10 steps of 1 ms; no pair within the
/// prediction distance is lost at any skin.
pub const BROAD_PHASE_SKIN: f64 = 1e-3;

/// An empty rapier world with the integration and contact settings of `spec` in `units`, contacts
/// of natural frequency `contact_hz` ([`PhysicsSpec::contact_frequency`]): what the cell and the
/// contact rig share.
pub fn empty_world(spec: &PhysicsSpec, contact_hz: f64, units: &Units) -> PhysicsWorld {
    let mut world = PhysicsWorld::new();
    world.broad_phase.change_detection_margin = Some(units.length(BROAD_PHASE_SKIN));
    let ip = &mut world.integration_parameters;
    // The "normalized" lengths below are in metres: rapier multiplies them by this.
    ip.length_unit = units.per_metre as Real;
    ip.num_solver_iterations = 1;
    ip.num_internal_stabilization_iterations = spec.stabilization_iterations;
    // Recycled contacts go stale: the peg sticks at the mouth (docs/physics.md, convergence).
    ip.contact_recycling = false;
    ip.contact_clustering = false;
    ip.normalized_prediction_distance = spec.prediction_distance as Real;
    ip.contact_softness.natural_frequency = contact_hz as Real;
    ip.contact_softness.damping_ratio = spec.contact_damping_ratio as Real;
    ip.static_contact_softness.natural_frequency = 2.0 * contact_hz as Real;
    ip.static_contact_softness.damping_ratio = spec.contact_damping_ratio as Real;
    world
}

/// The fixed links of the scenario's URDFs as bodies, and every arm and fixture collider's
/// collision groups ([`Role`]); the fixtures with their link names.
fn load_fixtures_and_groups(
    world: &mut PhysicsWorld,
    units: &Units,
    scenario: &Scenario,
    arms: [&ArmHandles; 2],
) -> Vec<(String, RigidBodyHandle)> {
    let fixtures: Vec<(String, RigidBodyHandle)> = scenario
        .fixtures
        .iter()
        .filter_map(|f| {
            load_fixture(
                world,
                units,
                &scenario.arms[f.model],
                &f.link,
                &f.t_world_link,
            )
            .map(|h| (f.link.clone(), h))
        })
        .collect();
    for ((arm, role), model) in arms
        .into_iter()
        .zip([Role::ArmA, Role::ArmB])
        .zip(&scenario.arms)
    {
        let proximal = model.proximal_links();
        for (name, body) in &arm.bodies {
            let role = if proximal.contains(name) {
                role.proximal()
            } else {
                role
            };
            for c in world.bodies[*body].colliders().to_vec() {
                world.colliders[c].set_collision_groups(role.groups());
            }
        }
    }
    for (_, body) in &fixtures {
        for c in world.bodies[*body].colliders().to_vec() {
            world.colliders[c].set_collision_groups(Role::Fixture.groups());
        }
    }
    fixtures
}

impl CellWorld {
    /// Builds the world of `scenario`: both arms of `cell` at `q0`, the block on arm A's flange,
    /// the peg on arm B's.
    pub fn new(scenario: &Scenario, cell: &DualArmCell, q0: &CellVector) -> Result<Self> {
        let s = &scenario.spec();
        let (spec, peg, hole) = (&s.physics, &s.peg, &s.hole);
        let units = Units {
            per_metre: spec.length_unit,
        };
        let mut world = empty_world(spec, spec.contact_frequency(hole), &units);
        world.gravity = units.gravity(9.81);

        let qa: Vec<f64> = q0.iter().take(ARM_DOF).copied().collect();
        let qb: Vec<f64> = q0.iter().skip(ARM_DOF).copied().collect();
        let arm_a = load_arm(
            &mut world,
            &units,
            &scenario.arms[0],
            &cell.t_world_base_a,
            &qa,
        )?;
        let arm_b = load_arm(
            &mut world,
            &units,
            &scenario.arms[1],
            &cell.t_world_base_b,
            &qb,
        )?;
        let fixtures = load_fixtures_and_groups(&mut world, &units, scenario, [&arm_a, &arm_b]);
        let block = hole_colliders(
            &units,
            &(cell.t_flange_obj * scenario.hole().t_obj_hole),
            peg,
            hole,
            s.object.hole_axis.index(),
            spec,
        )
        .into_iter()
        .map(|c| {
            world
                .colliders
                .insert_with_parent(c, arm_a.flange, &mut world.bodies)
        })
        .collect();
        let peg_handle = world.colliders.insert_with_parent(
            peg_collider(&units, &cell.t_flange_tool, peg, spec),
            arm_b.flange,
            &mut world.bodies,
        );
        for arm in [&arm_a, &arm_b] {
            let mb = world
                .multibody_joints
                .get_multibody_mut(arm.multibody)
                .expect("arm multibody");
            mb.forward_kinematics(&world.bodies, true);
            mb.update_rigid_bodies(&mut world.bodies, true);
        }
        let contacts = LoadPathContacts::new(
            &world.bodies,
            &world.colliders,
            units.length(spec.active_contact_distance),
            units.length(spec.prediction_distance),
        );
        let mut out = Self {
            world,
            arms: [arm_a, arm_b],
            fixtures,
            peg: peg_handle,
            block,
            spec: spec.clone(),
            peg_length: peg.length,
            t_flange_obj: cell.t_flange_obj,
            t_flange_tool: cell.t_flange_tool,
            steps: 0,
            units,
            source: scenario.path.clone(),
            contacts,
            drive: Drive::default(),
        };
        let k = CellVector::repeat(100.0);
        out.set_impedance(q0, &k);
        Ok(out)
    }

    /// What a collider is, for messages: the peg, the block, or an arm's link.
    fn collider_name(&self, c: ColliderHandle) -> String {
        if c == self.peg {
            return "the peg".into();
        }
        if self.block.contains(&c) {
            return "the block".into();
        }
        let body = self.world.colliders[c].parent();
        for (arm, handles) in self.arms.iter().enumerate() {
            if let Some((n, _)) = handles.bodies.iter().find(|(_, h)| Some(*h) == body) {
                return format!("arm {}'s `{n}`", ["A", "B"][arm]);
            }
        }
        if let Some((n, _)) = self.fixtures.iter().find(|(_, h)| Some(*h) == body) {
            return format!("the fixed link `{n}`");
        }
        "an unknown body".into()
    }

    /// The contacts of the last step other than the peg's with the block: arm against arm,
    /// an arm against the other's load (the peg against arm A's hand too: the F/T sensor reads
    /// it, this names it), anything against a fixed link.
    fn collisions(&self, h: f64, out: &mut Vec<Collision>) {
        out.clear();
        for pair in self.world.narrow_phase.contact_pairs() {
            // Most pairs touch nothing: the cheap test first (the peg's 97 block pairs are most
            // of them, and `block.contains` is a scan).
            if !pair.has_any_active_contact() {
                continue;
            }
            let (a, b) = (pair.collider1, pair.collider2);
            let peg_in_hole = (a == self.peg && self.block.contains(&b))
                || (b == self.peg && self.block.contains(&a));
            if peg_in_hole {
                continue;
            }
            let mut lambda = 0.0;
            for m in pair.solver_manifolds() {
                for sc in &m.data.solver_contacts {
                    if let Some(p) = m.points.get(sc.contact_indices()[0] as usize) {
                        lambda += p.data.impulse.max(0.0) as f64;
                    }
                }
            }
            if lambda > 0.0 {
                out.push(Collision {
                    between: [
                        self.collider_name(pair.collider1),
                        self.collider_name(pair.collider2),
                    ],
                    force_n: self.units.force_si(&Vector3::new(lambda / h, 0.0, 0.0)).x,
                });
            }
        }
    }

    /// Fails when any two bodies of different arms (peg and block included) overlap by more than
    /// 0.1 mm at the current poses. Takes one physics step of 1 µs to fill the narrow phase
    /// (rapier's stand-alone collision pass would keep the bodies out of the simulation islands).
    pub fn check_start_collisions(&mut self) -> Result<()> {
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
                let depth = |dist: Real| self.units.length_si(dist);
                if let Some(p) = m.points.iter().find(|p| depth(p.dist) < -1e-4) {
                    return Err(Error::World {
                        path: self.source.clone(),
                        message: format!(
                            "the start pose is in collision: {} and {} overlap by {:.2} mm",
                            self.collider_name(pair.collider1),
                            self.collider_name(pair.collider2),
                            -1e3 * depth(p.dist)
                        ),
                    });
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

    /// The torque each joint's drive exerts now (N·m), τ = k(rest − q) − d q̇ of the springs
    /// last set: what a joint torque sensor reads (gravity is compensated exactly, so none of
    /// it is gravity's).
    /// `q`, `v`: the joints' angles and velocities now ([`Self::joint_angles`],
    /// [`Self::joint_velocities`]).
    pub fn joint_torques(&self, q: &CellVector, v: &CellVector) -> CellVector {
        let d = &self.drive;
        CellVector::from_fn(|j, _| d.k[j] * (d.rest[j] - q[j]) - d.d[j] * v[j])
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
                let r = rotation_matrix(rot);
                let i_world = r * mat3(i_local) * r.transpose();
                let j = mb.body_jacobian(link.link_id());
                // No DoF after the link's own moves it: those columns add exact zeros.
                let leading = (link.assembly_id() + link.joint().ndofs()).min(j.ncols());
                for i in 0..ARM_DOF {
                    let c = self.arms[arm].dofs[i];
                    if c >= leading {
                        continue;
                    }
                    let jv = Vector3::new(j[(0, c)] as f64, j[(1, c)] as f64, j[(2, c)] as f64);
                    let jw = Vector3::new(j[(3, c)] as f64, j[(4, c)] as f64, j[(5, c)] as f64);
                    m[arm * ARM_DOF + i] += mass * jv.norm_squared() + jw.dot(&(i_world * jw));
                }
            }
        }
        m.map(|mi| self.units.inertia_si(mi))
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
        let mut cmd = JointCommand::hold(*q_rest, *k);
        cmd.qdot_cmd = *qdot;
        self.set_command(&cmd);
    }

    /// A joint-impedance command: τ = k(q_cmd − q) + d(q̇_cmd − q̇) + τ_ff, d = 2ζ√(k m_ii(q))
    /// with the command's ζ or `physics.damping_ratio`. rapier's implicit spring realises it
    /// exactly by its rest angle: q_cmd + (d/k)·q̇_cmd + τ_ff/k (a spring's force at that rest is
    /// the one above). A joint with k = 0 is free (its τ_ff was refused by the plant).
    pub fn set_command(&mut self, cmd: &JointCommand) {
        let m = self.joint_inertia_diagonal();
        let (k, q_rest, qdot, tau) = (&cmd.k_joint, &cmd.q_cmd, &cmd.qdot_cmd, &cmd.tau_ff);
        for arm in 0..2 {
            // Only the indices: the handles' link names need not be copied every tick.
            let handles = &self.arms[arm];
            let mb = self
                .world
                .multibody_joints
                .get_multibody_mut(handles.multibody)
                .expect("arm multibody");
            for i in 0..ARM_DOF {
                let j = arm * ARM_DOF + i;
                let zeta = cmd.damping_ratio.map_or(self.spec.damping_ratio, |z| z[j]);
                let d = 2.0 * zeta * (k[j] * m[j]).sqrt();
                let rest = if k[j] > 0.0 {
                    q_rest[j] + d / k[j] * qdot[j] + tau[j] / k[j]
                } else {
                    q_rest[j]
                };
                mb.link_mut(handles.links[i])
                    .expect("link")
                    .joint
                    .set_spring(3, self.units.joint_gain(k[j]), rest as Real);
                mb.damping_mut()[handles.dofs[i]] = self.units.joint_gain(d);
                self.drive.k[j] = k[j];
                self.drive.rest[j] = rest;
                self.drive.d[j] = d;
            }
        }
    }

    /// A text fingerprint of the model rapier integrates: the integration parameters, every
    /// body's mass properties and pose, every collider's shape (type, bounds, unit-density mass
    /// properties), pose, friction and skin, and every joint's spring and damping. Two scenarios
    /// whose fingerprints agree simulate identically; the tests use it to show that a scenario
    /// field reaches the physics.
    pub fn describe(&self) -> String {
        use std::fmt::Write as _;
        let w = &self.world;
        let mut out = format!("{:?}\n", w.integration_parameters);
        let _ = writeln!(out, "gravity {:?}", w.gravity);
        let _ = writeln!(out, "{}", self.contacts.describe());
        for (h, b) in w.bodies.iter() {
            let _ = writeln!(
                out,
                "body {h:?}: mass {:?} inertia {:?} pose {:?} gravity scale {}",
                b.mass(),
                b.mass_properties().local_mprops,
                b.position(),
                b.gravity_scale()
            );
        }
        for (h, c) in w.colliders.iter() {
            let shape = c.shape();
            let _ = writeln!(
                out,
                "collider {h:?}: {:?} {:?} {:?} pose {:?} friction {} skin {} mass {:?}",
                shape.shape_type(),
                shape.compute_local_aabb(),
                shape.mass_properties(1.0),
                c.position(),
                c.friction(),
                c.contact_skin(),
                c.mass()
            );
        }
        for (a, arm) in self.arms.iter().enumerate() {
            let mb = self.multibody(a);
            for (i, l) in arm.links.iter().enumerate() {
                let _ = writeln!(
                    out,
                    "joint {i}: {:?} damping {}",
                    mb.link(*l).map(|l| &l.joint.data),
                    mb.damping()[arm.dofs[i]]
                );
            }
        }
        out
    }

    /// Pose of an arm's flange in the world.
    pub fn flange_pose(&self, arm: usize) -> Isometry3<f64> {
        self.units
            .pose_si(self.world.bodies[self.arms[arm].flange].position())
    }

    /// Σ_obj and Σ_T in the world, as the simulator has them.
    pub fn object_and_tool(&self) -> (Isometry3<f64>, Isometry3<f64>) {
        (
            self.flange_pose(0) * self.t_flange_obj,
            self.flange_pose(1) * self.t_flange_tool,
        )
    }

    /// Pose of the F/T sensor's measuring face in the world: the peg's base, axes of Σ_T.
    pub fn sensor_pose(&self) -> Isometry3<f64> {
        self.flange_pose(1) * self.t_flange_tool * Translation3::new(0.0, 0.0, -self.peg_length)
    }

    /// Advances the world by `dt` in `spec.substeps` steps, writing into `reading` the F/T wrench
    /// averaged over the substeps and the contacts of the last substep; a NaN or a joint faster
    /// than `spec.max_joint_speed` is divergence.
    pub fn advance(&mut self, dt: f64, reading: &mut ContactReading) -> Result<()> {
        let n = self.spec.substeps.max(1);
        let h = dt / n as f64;
        self.world.integration_parameters.dt = h as Real;
        reading.wrench = Default::default();
        for _ in 0..n {
            let pairs = self.world.narrow_phase.contact_pairs();
            self.contacts.prepare(
                &self.world.bodies,
                &self.world.colliders,
                pairs.map(|p| (p.collider1, p.collider2)),
                h as Real,
            );
            self.world.step_with_events(&self.contacts, &());
            self.steps += 1;
            let w = sensor::read(
                &self.world,
                &self.units,
                self.peg,
                &self.sensor_pose(),
                h,
                &mut reading.points,
            );
            reading.wrench.force += w.force / n as f64;
            reading.wrench.torque += w.torque / n as f64;
            reading.wrench.force_world += w.force_world / n as f64;
        }
        reading.t_world_sensor = self.sensor_pose();
        self.collisions(h, &mut reading.collisions);
        let q = self.joint_angles();
        let v = self.joint_velocities();
        if let Some(i) = (0..CELL_DOF).find(|&i| !q[i].is_finite() || !v[i].is_finite()) {
            return Err(Error::Diverged(Divergence::NotFinite { joint: i + 1 }));
        }
        if let Some(i) = (0..CELL_DOF).find(|&i| v[i].abs() > self.spec.max_joint_speed) {
            return Err(Error::Diverged(Divergence::TooFast {
                joint: i + 1,
                speed: v[i],
                limit: self.spec.max_joint_speed,
            }));
        }
        Ok(())
    }
}
