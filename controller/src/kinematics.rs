//! Forward kinematics, geometric Jacobians and their analytic derivatives for one arm.
//!
//! Everything here is in the arm's base frame; [`express_in`] rotates a Jacobian into another frame.

use nalgebra::{Isometry3, Rotation3, UnitQuaternion, Vector3};

use crate::{ARM_DOF, ArmJacobian, ArmVector, RevoluteJoint, SerialChain};

/// Poses of one arm at a joint configuration, all in the base frame.
#[derive(Clone, Debug)]
pub struct ChainState {
    /// Frame of revolute joint i after its rotation (= pose of the link it drives): `t_base_joint[i]`.
    pub t_base_joint: [Isometry3<f64>; ARM_DOF],
    /// Joint axes in the base frame (unit): z_i of the geometric Jacobian.
    pub axes: [Vector3<f64>; ARM_DOF],
    /// Tip (flange) pose: `t_base_flange`.
    pub t_base_tip: Isometry3<f64>,
}

impl ChainState {
    /// Origin o_i of joint i in the base frame.
    #[inline]
    pub fn joint_origin(&self, i: usize) -> Vector3<f64> {
        self.t_base_joint[i].translation.vector
    }
}

impl SerialChain {
    /// Forward kinematics: every joint frame and the tip pose. Allocation-free.
    pub fn forward(&self, q: &ArmVector) -> ChainState {
        let mut t = Isometry3::identity();
        let mut t_base_joint = [Isometry3::identity(); ARM_DOF];
        let mut axes = [Vector3::zeros(); ARM_DOF];
        for (i, joint) in self.joints.iter().enumerate() {
            let at_origin = through_joint(&mut t, joint, q[i]);
            axes[i] = at_origin * joint.axis.into_inner();
            t_base_joint[i] = t;
        }
        let t_base_tip = t * self.tip_offset();
        ChainState {
            t_base_joint,
            axes,
            t_base_tip,
        }
    }

    /// The tip pose of [`Self::forward`] alone, by the same products (so the same bits), without
    /// the joint frames and axes a Jacobian needs: the controller's measured pose.
    pub fn tip_pose(&self, q: &ArmVector) -> Isometry3<f64> {
        let mut t = Isometry3::identity();
        for (i, joint) in self.joints.iter().enumerate() {
            through_joint(&mut t, joint, q[i]);
        }
        t * self.tip_offset()
    }

    /// Pose of every link on the chain (name, `t_base_link`), base link first, tip last.
    pub fn link_poses(&self, q: &ArmVector) -> Vec<(String, Isometry3<f64>)> {
        let state = self.forward(q);
        self.links
            .iter()
            .map(|link| {
                let t = match link.after_joint {
                    Some(i) => state.t_base_joint[i] * link.offset,
                    None => link.offset,
                };
                (link.name.clone(), t)
            })
            .collect()
    }
}

/// Carries `t` through `joint` at `angle`, its fixed origin and then its rotation; returns the
/// rotation in between, which holds the joint's axis. The one product of the chain that
/// [`SerialChain::forward`] and [`SerialChain::tip_pose`] share, so their tips agree to the bit.
/// Always inlined: as a call per joint it cost a hole_z run 8 M instructions (+0.17 %).
#[inline(always)]
fn through_joint(t: &mut Isometry3<f64>, joint: &RevoluteJoint, angle: f64) -> UnitQuaternion<f64> {
    *t *= joint.origin;
    let at_origin = t.rotation;
    *t *= UnitQuaternion::from_axis_angle(&joint.axis, angle);
    at_origin
}

/// Geometric Jacobian of a point rigidly attached to the tip link, in the base frame.
///
/// `p_base` is the point's position in the base frame; column i is `[z_i × (p − o_i); z_i]`.
pub fn point_jacobian(state: &ChainState, p_base: &Vector3<f64>) -> ArmJacobian {
    link_point_jacobian(state, ARM_DOF - 1, p_base)
}

/// Geometric Jacobian of a point rigidly attached to the link driven by joint `last_joint`
/// (columns after it are zero), in the base frame.
pub fn link_point_jacobian(
    state: &ChainState,
    last_joint: usize,
    p_base: &Vector3<f64>,
) -> ArmJacobian {
    let mut j = ArmJacobian::zeros();
    for i in 0..=last_joint.min(ARM_DOF - 1) {
        let z = state.axes[i];
        let lin = z.cross(&(p_base - state.joint_origin(i)));
        j.fixed_view_mut::<3, 1>(0, i).copy_from(&lin);
        j.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
    }
    j
}

/// Analytic ∂J/∂q_k (k = 0..7) of [`point_jacobian`] for a point on the tip link.
///
/// With J_v,i = z_i × (p − o_i) and J_ω,i = z_i:
/// * angular: ∂z_i/∂q_k = z_k × z_i for k < i, else 0;
/// * linear: ∂J_v,i/∂q_k = z_k × J_v,i for k ≤ i, and z_i × J_v,k for k > i.
pub fn point_jacobian_derivatives(state: &ChainState, jac: &ArmJacobian) -> [ArmJacobian; ARM_DOF] {
    std::array::from_fn(|k| {
        let zk = state.axes[k];
        let mut d = ArmJacobian::zeros();
        for i in 0..ARM_DOF {
            let zi = state.axes[i];
            let jv_i: Vector3<f64> = jac.fixed_view::<3, 1>(0, i).into_owned();
            let (lin, ang) = if k <= i {
                let ang = if k < i {
                    zk.cross(&zi)
                } else {
                    Vector3::zeros()
                };
                (zk.cross(&jv_i), ang)
            } else {
                let jv_k: Vector3<f64> = jac.fixed_view::<3, 1>(0, k).into_owned();
                (zi.cross(&jv_k), Vector3::zeros())
            };
            d.fixed_view_mut::<3, 1>(0, i).copy_from(&lin);
            d.fixed_view_mut::<3, 1>(3, i).copy_from(&ang);
        }
        d
    })
}

/// The directional derivative Σ_k ∂J/∂q_k v_k of [`point_jacobian`] (J̇ for q̇ = `v`), without
/// building the seven partials of [`point_jacobian_derivatives`].
///
/// `axes` (the z_i) and `jac` may be expressed in any one frame fixed to the base — or rotated
/// into another frame together: the formula is made of cross products, so J̇ comes out in the
/// frame they are given in.
///
/// Summing their column formulas over k: with ω_{<i} = Σ_{k<i} v_k z_k (the angular velocity of
/// joint i's frame) and v_{>i} = Σ_{k>i} v_k J_v,k (the tip's velocity from the joints after i),
/// column i is `[ω_{≤i} × J_v,i + z_i × v_{>i}; ω_{<i} × z_i]`.
pub fn point_jacobian_rate(
    axes: &[Vector3<f64>; ARM_DOF],
    jac: &ArmJacobian,
    v: &ArmVector,
) -> ArmJacobian {
    let jv = |i: usize| -> Vector3<f64> { jac.fixed_view::<3, 1>(0, i).into_owned() };
    let mut after = [Vector3::zeros(); ARM_DOF];
    for i in (0..ARM_DOF - 1).rev() {
        after[i] = after[i + 1] + jv(i + 1) * v[i + 1];
    }
    let mut d = ArmJacobian::zeros();
    let mut omega = Vector3::zeros();
    for i in 0..ARM_DOF {
        let zi = axes[i];
        let ang = omega.cross(&zi);
        omega += zi * v[i];
        let lin = omega.cross(&jv(i)) + zi.cross(&after[i]);
        d.fixed_view_mut::<3, 1>(0, i).copy_from(&lin);
        d.fixed_view_mut::<3, 1>(3, i).copy_from(&ang);
    }
    d
}

/// Re-expresses a Jacobian's rows in another frame: `blockdiag(R, R) · J` with `r` = R_new_old.
pub fn express_in(r: &Rotation3<f64>, jac: &ArmJacobian) -> ArmJacobian {
    let m = r.matrix();
    let mut out = ArmJacobian::zeros();
    out.fixed_rows_mut::<3>(0)
        .copy_from(&(m * jac.fixed_rows::<3>(0)));
    out.fixed_rows_mut::<3>(3)
        .copy_from(&(m * jac.fixed_rows::<3>(3)));
    out
}
