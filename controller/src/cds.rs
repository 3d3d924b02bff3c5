//! Configuration dependent stiffness (paper Eq. 4–10): how null-space motion and the two common
//! mode stiffnesses change K_c, and the update that drives K_c towards K_cd.
//!
//! The paper prints J_γi and J_Kcms,i without the outer −K_c(·)K_c of Eq. 4, which makes them
//! derivatives of the compliance, not of K_c; stepping with them moves e_K the wrong way. Here both
//! are derived from Eq. 4, dK_c = −K_c dC K_c with C = J_R K_J⁻¹ J_Rᵀ, and checked against finite
//! differences of vec(K_c).

use nalgebra::SMatrix;

use crate::stiffness::symvec::{sym_vec, sym_vec_of_product};
use crate::{CELL_DOF, CellVector, Matrix6, RelativeJacobian, SYM6_LEN, SymVec};

/// Dimension of the null space of the stacked task Jacobian [J_1; J_R] (14 − 3 − 6): the subspace
/// C of Eq. 12 in which CDS moves.
pub const NULL_DIM: usize = CELL_DOF - 9;
/// Unknowns of Eq. 9: the null-space velocities γ̇ then the two k̇_cms.
pub const Y_DIM: usize = NULL_DIM + 2;

/// Orthonormal null-space basis (columns).
pub type NullBasis = SMatrix<f64, CELL_DOF, NULL_DIM>;
/// J_y of Eq. 9: 21 × (5 + 2).
pub type StiffnessJacobian = SMatrix<f64, SYM6_LEN, Y_DIM>;

/// dJ_R/dt for a joint velocity: Σ_k ∂J_R/∂q_k q̇_k (the dJ_R/dq [q̇] of P1, P2).
pub fn jacobian_rate(dj_rel: &[RelativeJacobian; CELL_DOF], qdot: &CellVector) -> RelativeJacobian {
    let mut out = RelativeJacobian::zeros();
    for (k, dj) in dj_rel.iter().enumerate() {
        if qdot[k] != 0.0 {
            out += dj * qdot[k];
        }
    }
    out
}

/// Eq. 4 for joint motion alone (K̇_J = 0): K̇_c = −K_c [J̇_R K_J⁻¹ J_Rᵀ + (·)ᵀ] K_c.
/// This is −K_c [P + Pᵀ] K_c of Eq. 6 with P = P1 (task motion) or P2 (null-space motion).
pub fn stiffness_rate_from_motion(
    k_c: &Matrix6,
    j_rel: &RelativeJacobian,
    j_rel_rate: &RelativeJacobian,
    k_joint: &CellVector,
) -> Matrix6 {
    MotionRate::new(k_c, j_rel, k_joint).matrix(j_rel_rate)
}

/// The factors of −K_c [P + Pᵀ] K_c (Eq. 6's P1, P2) that do not depend on J̇_R, made once for
/// Eq. 9's five γ columns: (J_R K_J⁻¹)ᵀ, −K_c and K_cᵀ, each the operand nalgebra formed inside
/// every product before, so the same numbers.
struct MotionRate {
    /// (J_R K_J⁻¹)ᵀ, 14×6.
    jk_t: SMatrix<f64, CELL_DOF, 6>,
    neg_k_c: Matrix6,
    k_c: Matrix6,
    k_c_t: Matrix6,
}

impl MotionRate {
    fn new(k_c: &Matrix6, j_rel: &RelativeJacobian, k_joint: &CellVector) -> Self {
        let mut jk = *j_rel;
        for (i, mut col) in jk.column_iter_mut().enumerate() {
            col /= k_joint[i];
        }
        Self {
            jk_t: jk.transpose(),
            neg_k_c: -k_c,
            k_c: *k_c,
            k_c_t: k_c.transpose(),
        }
    }

    /// −K_c [P + Pᵀ] with P = J̇_R K_J⁻¹ J_Rᵀ: [`Self::matrix`] before its last product.
    fn left(&self, j_rel_rate: &RelativeJacobian) -> Matrix6 {
        let p = j_rel_rate * self.jk_t;
        self.neg_k_c * (p + p.transpose())
    }

    fn matrix(&self, j_rel_rate: &RelativeJacobian) -> Matrix6 {
        self.left(j_rel_rate) * self.k_c
    }

    /// vec{[`Self::matrix`]}: only the upper triangle of the last product, bit for bit
    /// `sym_vec(&self.matrix(..))` (what Eq. 9's γ columns need, at fewer products).
    fn vec(&self, j_rel_rate: &RelativeJacobian) -> SymVec {
        sym_vec_of_product(&self.left(j_rel_rate), &self.k_c_t)
    }
}

/// Eq. 4 for joint-stiffness change alone (P3): K̇_c = −K_c J_R d(K_J⁻¹)/dt J_Rᵀ K_c with
/// d(K_J⁻¹)/dt = −K_J⁻² K̇_J.
pub fn stiffness_rate_from_joint_stiffness(
    k_c: &Matrix6,
    j_rel: &RelativeJacobian,
    k_joint: &CellVector,
    k_joint_rate: &CellVector,
) -> Matrix6 {
    let mut jk = *j_rel;
    for (i, mut col) in jk.column_iter_mut().enumerate() {
        col *= k_joint_rate[i] / (k_joint[i] * k_joint[i]);
    }
    k_c * (jk * j_rel.transpose()) * k_c
}

/// Eq. 9: J_y = [J_γ J_Kcms], the Jacobian of vec(K_c) w.r.t. the null-space velocities along
/// `basis`'s columns and the two common mode stiffnesses (`scales_a`, `scales_b` = ∂K_J/∂k_cms,i).
///
/// `rate_along(n)` is J̇_R for q̇ = n (Eq. 4's dJ_R/dq [n]): the controller passes
/// [`crate::dual_arm::RelativeJacobianRate::along`], one directional derivative per
/// column instead of all 14 partials. Columns with `active[i] == false` are left zero
/// (`cms_only` needs no γ columns: a third of its tick went into them).
pub fn stiffness_jacobian(
    k_c: &Matrix6,
    j_rel: &RelativeJacobian,
    rate_along: impl Fn(&CellVector) -> RelativeJacobian,
    k_joint: &CellVector,
    basis: &NullBasis,
    scales: [&CellVector; 2],
    active: &[bool; Y_DIM],
) -> StiffnessJacobian {
    let mut j_y = StiffnessJacobian::zeros();
    let motion = MotionRate::new(k_c, j_rel, k_joint);
    for i in (0..NULL_DIM).filter(|&i| active[i]) {
        let n_i: CellVector = basis.column(i).into_owned();
        let col: SymVec = motion.vec(&rate_along(&n_i));
        j_y.set_column(i, &col);
    }
    // P3 of Eq. 6 as G diag(k̇_J/k_J²) Gᵀ with G = K_c J_R shared by both columns: half the
    // products of `stiffness_rate_from_joint_stiffness`.
    let g = k_c * j_rel;
    for (i, s) in scales
        .iter()
        .enumerate()
        .filter(|(i, _)| active[NULL_DIM + i])
    {
        let mut gs = g;
        for (c, mut col) in gs.column_iter_mut().enumerate() {
            col *= s[c] / (k_joint[c] * k_joint[c]);
        }
        j_y.set_column(NULL_DIM + i, &sym_vec_of_product(&gs, &g));
    }
    j_y
}

/// Eq. 10 with damped least squares: ẏ = J_y⁺ r, r = vec(dK̃_c/dt) + K_ps e_s.
///
/// The columns are scaled to unit norm before damping (γ̇ in rad/s and k̇_cms in N·m/rad/s differ by
/// orders of magnitude), so `damping` is dimensionless. Columns with `active[i] == false` are held
/// at zero (γ̇ = 0 for the `cms_only` mode). Returns ẏ and a lower bound of the condition number
/// of the scaled, damped J_y (the ratio of its normal matrix's extreme Cholesky pivots, square-rooted).
pub fn stiffness_update(
    j_y: &StiffnessJacobian,
    rhs: &SymVec,
    active: &[bool; Y_DIM],
    damping: f64,
) -> (SMatrix<f64, Y_DIM, 1>, f64) {
    stiffness_update_with_prior(j_y, rhs, active, damping, 0.0, &SMatrix::zeros())
}

/// [`stiffness_update`] with a prior on the null-space velocities, the posture term of
/// `controller.posture_weight` (w):
/// ẏ = argmin ‖J_y ẏ − r‖² + λ_d‖ẏ‖² + w Σᵢ ‖J_y,i‖² (γ̇ᵢ − γ̇ᵢ*)², all in the column-scaled
/// variables, so that a deviation from the wanted γ̇* costs what it would do to K_c and w is
/// dimensionless. The k̇_cms are not in the prior: CMS keeps reducing e_K whatever posture is
/// held. w = 0 is [`stiffness_update`] to the bit.
pub fn stiffness_update_with_prior(
    j_y: &StiffnessJacobian,
    rhs: &SymVec,
    active: &[bool; Y_DIM],
    damping: f64,
    weight: f64,
    target: &SMatrix<f64, Y_DIM, 1>,
) -> (SMatrix<f64, Y_DIM, 1>, f64) {
    let mut scale = [0.0; Y_DIM];
    let mut a = *j_y;
    for i in 0..Y_DIM {
        let n = j_y.column(i).norm();
        scale[i] = if active[i] && n > 0.0 { 1.0 / n } else { 0.0 };
        let mut col = a.column_mut(i);
        col *= scale[i];
    }
    let mut normal = a.transpose() * a;
    for i in 0..Y_DIM {
        if scale[i] == 0.0 {
            normal[(i, i)] = 1.0;
        } else {
            normal[(i, i)] += damping;
        }
    }
    let mut b = a.transpose() * rhs;
    if weight > 0.0 {
        for i in (0..NULL_DIM).filter(|&i| scale[i] != 0.0) {
            normal[(i, i)] += weight;
            b[i] += weight * target[i] / scale[i];
        }
    }
    // The Cholesky pivots L_ii² of an SPD matrix lie between its extreme eigenvalues, so their
    // ratio is a lower bound of κ(AᵀA + λI) (exact eigenvalues cost a fifth of the tick).
    let (z, cond) = match normal.cholesky() {
        Some(c) => {
            let d = c.l_dirty().diagonal();
            let ratio = d.max() / d.min().max(f64::MIN_POSITIVE);
            (c.solve(&b), ratio)
        }
        None => (SMatrix::zeros(), f64::INFINITY),
    };
    let y = SMatrix::<f64, Y_DIM, 1>::from_fn(|i, _| z[i] * scale[i]);
    (y, cond)
}

/// The right-hand side of Eq. 10, r = vec(dK̃_c/dt) + K_ps e_s, with
/// dK̃_c/dt = dK_cd/dt + K_c [P1 + P1ᵀ] K_c (Eq. 9's definition): the desired rate less what the
/// task motion `j_rel_rate_tasks` = dJ_R/dq [q̇_tasks] already does to K_c (its P1 terms).
pub fn stiffness_update_target(
    k_desired_rate: &Matrix6,
    k_c: &Matrix6,
    j_rel: &RelativeJacobian,
    j_rel_rate_tasks: &RelativeJacobian,
    k_joint: &CellVector,
    e_s: &SymVec,
    k_ps: f64,
) -> SymVec {
    let task_rate = MotionRate::new(k_c, j_rel, k_joint).vec(j_rel_rate_tasks);
    sym_vec(k_desired_rate) - task_rate + e_s * k_ps
}
