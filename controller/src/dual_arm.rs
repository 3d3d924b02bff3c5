//! Dual-arm kinematics (paper §II-A, Eq. 1): the relative pose of the tool in the object frame and
//! the relative Jacobian J_R mapping `q̇ = [q̇_A; q̇_B]` to the tool's twist relative to Σ_obj.

use nalgebra::{Isometry3, Matrix3, Rotation3, Vector3};

use crate::kinematics::{self, ChainState};
use crate::{ARM_DOF, ArmJacobian, ArmVector, CELL_DOF, CellVector, RelativeJacobian, SerialChain};

/// The cell: two arms, their bases in the world, the object on arm A and the tool on arm B.
#[derive(Clone, Debug)]
pub struct DualArmCell {
    /// Arm A, which rigidly holds the object.
    pub arm_a: SerialChain,
    /// Arm B, which holds the tool (peg).
    pub arm_b: SerialChain,
    /// Pose of arm A's base in the world.
    pub t_world_base_a: Isometry3<f64>,
    /// Pose of arm B's base in the world.
    pub t_world_base_b: Isometry3<f64>,
    /// Object frame Σ_obj (the hole frame) on arm A's flange.
    pub t_flange_obj: Isometry3<f64>,
    /// Tool frame Σ_T (the peg tip) on arm B's flange.
    pub t_flange_tool: Isometry3<f64>,
}

/// Kinematic state of the cell at one configuration.
#[derive(Clone, Debug)]
pub struct DualArmState {
    /// The configuration `[q_A; q_B]`.
    pub q: CellVector,
    /// Arm A's chain in its base frame.
    pub arm_a: ChainState,
    /// Arm B's chain in its base frame.
    pub arm_b: ChainState,
    /// Σ_obj in the world.
    pub t_world_obj: Isometry3<f64>,
    /// Σ_T in the world.
    pub t_world_tool: Isometry3<f64>,
    /// Σ_T in Σ_obj.
    pub t_obj_tool: Isometry3<f64>,
    /// Jacobian of the object origin in arm A's base frame, 6×7.
    pub j_base_a_obj: ArmJacobian,
    /// Jacobian of the tool origin in arm B's base frame, 6×7.
    pub j_base_b_tool: ArmJacobian,
    /// Jacobian of the object origin (arm A), world frame, 6×7.
    pub j_world_obj: ArmJacobian,
    /// Jacobian of the tool origin (arm B), world frame, 6×7.
    pub j_world_tool: ArmJacobian,
    /// World-frame axes of all 14 joints (arm A then arm B).
    pub axes_world: [Vector3<f64>; CELL_DOF],
    /// The relative Jacobian J_R (Eq. 1).
    pub j_rel: RelativeJacobian,
}

/// Splits the cell vector into the two arms' vectors.
pub fn split(q: &CellVector) -> (ArmVector, ArmVector) {
    (
        q.fixed_rows::<ARM_DOF>(0).into_owned(),
        q.fixed_rows::<ARM_DOF>(ARM_DOF).into_owned(),
    )
}

/// Joins two arms' vectors into the cell vector `[a; b]`.
pub fn join(a: &ArmVector, b: &ArmVector) -> CellVector {
    let mut q = CellVector::zeros();
    q.fixed_rows_mut::<ARM_DOF>(0).copy_from(a);
    q.fixed_rows_mut::<ARM_DOF>(ARM_DOF).copy_from(b);
    q
}

/// Eq. 1: the relative Jacobian from the world-frame Jacobians of the object origin (arm A) and the
/// tool origin (arm B).
///
/// With `R` = R_world_obj and `r = p_tool − p_obj` (world), the tool origin's coordinates in Σ_obj
/// change as `Rᵀ (ṗ_T − ṗ_obj − ω_obj × r)` and the relative angular velocity is `Rᵀ (ω_T − ω_obj)`,
/// so `J_R = blockdiag(Rᵀ, Rᵀ) · [[−J_A,v + [r]× J_A,ω, J_B,v], [−J_A,ω, J_B,ω]]`.
pub fn relative_jacobian(
    r_world_obj: &Rotation3<f64>,
    r: &Vector3<f64>,
    j_world_obj: &ArmJacobian,
    j_world_tool: &ArmJacobian,
) -> RelativeJacobian {
    let m = world_relative_jacobian(r, j_world_obj, j_world_tool);
    rotate_rows(&r_world_obj.matrix().transpose(), &m)
}

/// The world-frame factor M of J_R = blockdiag(Rᵀ, Rᵀ) M.
fn world_relative_jacobian(
    r: &Vector3<f64>,
    j_a: &ArmJacobian,
    j_b: &ArmJacobian,
) -> RelativeJacobian {
    let rx = r.cross_matrix();
    let mut m = RelativeJacobian::zeros();
    let jav = j_a.fixed_rows::<3>(0);
    let jaw = j_a.fixed_rows::<3>(3);
    m.fixed_view_mut::<3, ARM_DOF>(0, 0)
        .copy_from(&(-jav + rx * jaw));
    m.fixed_view_mut::<3, ARM_DOF>(3, 0).copy_from(&(-jaw));
    m.fixed_view_mut::<6, ARM_DOF>(0, ARM_DOF).copy_from(j_b);
    m
}

fn rotate_rows(rt: &Matrix3<f64>, m: &RelativeJacobian) -> RelativeJacobian {
    let mut out = RelativeJacobian::zeros();
    out.fixed_rows_mut::<3>(0)
        .copy_from(&(rt * m.fixed_rows::<3>(0)));
    out.fixed_rows_mut::<3>(3)
        .copy_from(&(rt * m.fixed_rows::<3>(3)));
    out
}

impl DualArmCell {
    /// `(T_world_obj, T_world_tool)` at `q`: the forward kinematics of [`Self::state`] without
    /// the Jacobians.
    pub fn frames(&self, q: &CellVector) -> (Isometry3<f64>, Isometry3<f64>) {
        let (qa, qb) = split(q);
        (
            self.t_world_base_a * self.arm_a.tip_pose(&qa) * self.t_flange_obj,
            self.t_world_base_b * self.arm_b.tip_pose(&qb) * self.t_flange_tool,
        )
    }

    /// Each joint's effort limit from the URDF (N·m), arm A then arm B: the bound of a
    /// command's feed-forward torque.
    pub fn effort_limits(&self) -> CellVector {
        join(
            &ArmVector::from(self.arm_a.effort_limits()),
            &ArmVector::from(self.arm_b.effort_limits()),
        )
    }

    /// Forward kinematics of both arms, the relative pose and J_R. Allocation-free.
    pub fn state(&self, q: &CellVector) -> DualArmState {
        let (qa, qb) = split(q);
        let arm_a = self.arm_a.forward(&qa);
        let arm_b = self.arm_b.forward(&qb);
        let t_world_obj = self.t_world_base_a * arm_a.t_base_tip * self.t_flange_obj;
        let t_world_tool = self.t_world_base_b * arm_b.t_base_tip * self.t_flange_tool;
        let t_obj_tool = t_world_obj.inverse() * t_world_tool;

        let p_obj_base_a = (arm_a.t_base_tip * self.t_flange_obj).translation.vector;
        let p_tool_base_b = (arm_b.t_base_tip * self.t_flange_tool).translation.vector;
        let r_wa = self.t_world_base_a.rotation.to_rotation_matrix();
        let r_wb = self.t_world_base_b.rotation.to_rotation_matrix();
        let j_base_a_obj = kinematics::point_jacobian(&arm_a, &p_obj_base_a);
        let j_base_b_tool = kinematics::point_jacobian(&arm_b, &p_tool_base_b);
        let j_world_obj = kinematics::express_in(&r_wa, &j_base_a_obj);
        let j_world_tool = kinematics::express_in(&r_wb, &j_base_b_tool);
        let axes_world = std::array::from_fn(|i| {
            if i < ARM_DOF {
                r_wa * arm_a.axes[i]
            } else {
                r_wb * arm_b.axes[i - ARM_DOF]
            }
        });
        let r = t_world_tool.translation.vector - t_world_obj.translation.vector;
        let j_rel = relative_jacobian(
            &t_world_obj.rotation.to_rotation_matrix(),
            &r,
            &j_world_obj,
            &j_world_tool,
        );
        DualArmState {
            q: *q,
            arm_a,
            arm_b,
            t_world_obj,
            t_world_tool,
            t_obj_tool,
            j_base_a_obj,
            j_base_b_tool,
            j_world_obj,
            j_world_tool,
            axes_world,
            j_rel,
        }
    }

    /// Analytic ∂J_R/∂q_k for k = 0..14 (the dJ_R/dq of Eq. 4), from the arms' ∂J/∂q and the
    /// derivatives of R_world_obj and r.
    pub fn relative_jacobian_derivatives(&self, s: &DualArmState) -> [RelativeJacobian; CELL_DOF] {
        let r_wa = self.t_world_base_a.rotation.to_rotation_matrix();
        let r_wb = self.t_world_base_b.rotation.to_rotation_matrix();
        // ∂J/∂q of the arms in their base frames; re-expressed in the world below (the base
        // rotations are constant).
        let da = kinematics::point_jacobian_derivatives(&s.arm_a, &s.j_base_a_obj);
        let db = kinematics::point_jacobian_derivatives(&s.arm_b, &s.j_base_b_tool);
        let rt = s
            .t_world_obj
            .rotation
            .to_rotation_matrix()
            .matrix()
            .transpose();
        let r = s.t_world_tool.translation.vector - s.t_world_obj.translation.vector;
        let m = world_relative_jacobian(&r, &s.j_world_obj, &s.j_world_tool);
        let jaw = s.j_world_obj.fixed_rows::<3>(3);
        std::array::from_fn(|k| {
            let mut dm = RelativeJacobian::zeros();
            if k < ARM_DOF {
                let dja = kinematics::express_in(&r_wa, &da[k]);
                let dr: Vector3<f64> = -s.j_world_obj.fixed_view::<3, 1>(0, k).into_owned();
                dm.fixed_view_mut::<3, ARM_DOF>(0, 0).copy_from(
                    &(-dja.fixed_rows::<3>(0)
                        + dr.cross_matrix() * jaw
                        + r.cross_matrix() * dja.fixed_rows::<3>(3)),
                );
                dm.fixed_view_mut::<3, ARM_DOF>(3, 0)
                    .copy_from(&(-dja.fixed_rows::<3>(3)));
                // ∂Rᵀ/∂q_k = −Rᵀ [z_k]×, z_k the world axis of arm A's joint k.
                let drt = -rt * s.axes_world[k].cross_matrix();
                rotate_rows(&drt, &m) + rotate_rows(&rt, &dm)
            } else {
                let kb = k - ARM_DOF;
                let djb = kinematics::express_in(&r_wb, &db[kb]);
                let dr: Vector3<f64> = s.j_world_tool.fixed_view::<3, 1>(0, kb).into_owned();
                dm.fixed_view_mut::<3, ARM_DOF>(0, 0)
                    .copy_from(&(dr.cross_matrix() * jaw));
                dm.fixed_view_mut::<6, ARM_DOF>(0, ARM_DOF).copy_from(&djb);
                rotate_rows(&rt, &dm)
            }
        })
    }
}

/// J̇_R = Σ_k ∂J_R/∂q_k q̇_k for any joint velocity at one configuration (the dJ_R/dq [q̇] of
/// Eq. 4's P1, P2), at the cost of about one of the 14 partials of
/// [`DualArmCell::relative_jacobian_derivatives`]: the controller needs six of these per tick,
/// not the partials.
///
/// Everything is rotated into Σ_obj once, in [`Self::new`]. The partials' terms are linear in
/// q̇: the rotation's −Rᵀ[z_k]× sums to −[ω_A]× applied to J_R (ω_A arm A's flange angular
/// velocity in Σ_obj), the lever's ∂r/∂q_k to ṙ, and the arms' ∂J/∂q_k to their J̇
/// ([`kinematics::point_jacobian_rate`], which works in whatever frame it is given).
#[derive(Clone, Debug)]
pub struct RelativeJacobianRate<'s> {
    axes_a: [Vector3<f64>; ARM_DOF],
    axes_b: [Vector3<f64>; ARM_DOF],
    /// Arm A's object Jacobian and arm B's tool Jacobian, in Σ_obj.
    j_a: ArmJacobian,
    j_b: ArmJacobian,
    /// r = p_tool − p_obj in Σ_obj.
    r: Vector3<f64>,
    j_rel: &'s RelativeJacobian,
}

impl<'s> RelativeJacobianRate<'s> {
    /// The Σ_obj-frame quantities of `s` that every rate shares.
    pub fn new(s: &'s DualArmState) -> Self {
        let rt = s.t_world_obj.rotation.inverse().to_rotation_matrix();
        let r = rt * (s.t_world_tool.translation.vector - s.t_world_obj.translation.vector);
        Self {
            axes_a: std::array::from_fn(|i| rt * s.axes_world[i]),
            axes_b: std::array::from_fn(|i| rt * s.axes_world[ARM_DOF + i]),
            j_a: kinematics::express_in(&rt, &s.j_world_obj),
            j_b: kinematics::express_in(&rt, &s.j_world_tool),
            r,
            j_rel: &s.j_rel,
        }
    }

    /// J̇_R for the joint velocity `qdot` (`[q̇_A; q̇_B]`).
    pub fn along(&self, qdot: &CellVector) -> RelativeJacobian {
        let (va, vb) = split(qdot);
        let dja = kinematics::point_jacobian_rate(&self.axes_a, &self.j_a, &va);
        let djb = kinematics::point_jacobian_rate(&self.axes_b, &self.j_b, &vb);
        let jaw = self.j_a.fixed_rows::<3>(3);
        let omega_a: Vector3<f64> = jaw * va;
        let r_dot: Vector3<f64> =
            self.j_b.fixed_rows::<3>(0) * vb - self.j_a.fixed_rows::<3>(0) * va;
        // Column by column with cross products, not [·]× matrices through nalgebra's `gemm`
        // (a strided loop per column that was half of this function): each sum in the order
        // the matrix forms added it, so the same numbers (`controller/tests/dual_arm.rs`).
        let mut out = RelativeJacobian::zeros();
        for i in 0..ARM_DOF {
            let col = |m: &ArmJacobian, row: usize| -> Vector3<f64> {
                m.fixed_view::<3, 1>(row, i).into_owned()
            };
            let lin = -col(&dja, 0) + r_dot.cross(&col(&self.j_a, 3)) + self.r.cross(&col(&dja, 3));
            out.fixed_view_mut::<3, 1>(0, i).copy_from(&lin);
            out.fixed_view_mut::<3, 1>(3, i).copy_from(&-col(&dja, 3));
        }
        out.fixed_view_mut::<6, ARM_DOF>(0, ARM_DOF).copy_from(&djb);
        // out −= [ω_A]× J_R, block by block: nalgebra's gemm(−1, [ω_A]×, J_R, 1) added the
        // three products to each entry in turn, the zero ones included.
        let w = omega_a;
        for c in 0..CELL_DOF {
            for block in [0, 3] {
                let j: Vector3<f64> = self.j_rel.fixed_view::<3, 1>(block, c).into_owned();
                let mut o = out.fixed_view_mut::<3, 1>(block, c);
                o[0] = (o[0] + w.z * j.y) - w.y * j.z;
                o[1] = (o[1] - w.z * j.x) + w.x * j.z;
                o[2] = (o[2] + w.y * j.x) - w.x * j.y;
            }
        }
        out
    }
}
