//! Task priority (paper Eq. 11–12, after Nakamura and Chiaverini): the object position first, the
//! relative tool motion second, the stiffness optimisation in what is left.
//!
//! Eq. 12 as printed has Ĵ₂ = J₂(I − J₂⁺J₂), which is identically zero; the standard form
//! Ĵ₂ = J₂(I − J₁⁺J₁) is used. The third term does not use the printed projector product
//! (I − J₁⁺J₁)(I − Ĵ₂⁺Ĵ₂), which with damped inverses leaks into both tasks; instead CDS moves
//! along an orthonormal basis of the null space of the stacked task Jacobian [J₁; J_R] (the
//! subspace C of Eq. 12, dimension 14 − 9 = 5), which disturbs neither task exactly.

use nalgebra::{SMatrix, Vector3};

use crate::cds::{NULL_DIM, NullBasis};
use crate::{ARM_DOF, CELL_DOF, CellVector, DualArmState, Vector6};

/// J₁ of Eq. 11: the object origin's linear velocity in the world, arm A's joints only (3×14).
pub type ObjectJacobian = SMatrix<f64, 3, CELL_DOF>;

/// Stacked task Jacobian [J₁; J_R] (9×14).
pub type TaskJacobian = SMatrix<f64, 9, CELL_DOF>;

/// J₁: rows of the world-frame object Jacobian's linear part, zeros for arm B.
pub fn object_jacobian(state: &DualArmState) -> ObjectJacobian {
    let mut j1 = ObjectJacobian::zeros();
    j1.fixed_view_mut::<3, ARM_DOF>(0, 0)
        .copy_from(&state.j_world_obj.fixed_rows::<3>(0));
    j1
}

/// Damped least-squares inverse B⁺ = Bᵀ(BBᵀ + λI)⁻¹ (paper §II-D, [28]).
pub fn dls_pinv<const R: usize>(
    b: &SMatrix<f64, R, CELL_DOF>,
    damping: f64,
) -> SMatrix<f64, CELL_DOF, R> {
    let bbt = b * b.transpose() + SMatrix::<f64, R, R>::identity() * damping;
    match bbt.cholesky() {
        Some(c) => b.transpose() * c.inverse(),
        None => SMatrix::zeros(),
    }
}

/// Result of [`prioritized_velocity`].
#[derive(Clone, Copy, Debug)]
pub struct TaskSolution {
    /// Joint velocity of the first two tasks (Eq. 12 without its third term).
    pub qdot: CellVector,
    /// Orthonormal basis of the null space of [J₁; J_R] (5 columns).
    pub null_basis: NullBasis,
    /// Numerical rank of [J₁; J_R] (9 when both tasks are feasible).
    pub rank: usize,
    /// σ_max/σ_min over the 9 task directions of [J₁; J_R].
    pub condition: f64,
}

/// Eq. 11–12: `q̇ = J₁⁺ṙ₁ + Ĵ₂⁺(ṙ₂ − J₂J₁⁺ṙ₁)` with Ĵ₂ = J₂(I − J₁⁺J₁), damped inverses, and the
/// null-space basis for the third term.
pub fn prioritized_velocity(
    state: &DualArmState,
    r1_dot: &Vector3<f64>,
    r2_dot: &Vector6,
    damping: f64,
) -> TaskSolution {
    let j1 = object_jacobian(state);
    let j2 = state.j_rel;
    let j1_pinv = dls_pinv(&j1, damping);
    let q1 = j1_pinv * r1_dot;
    // Ĵ₂ = J₂(I − J₁⁺J₁) = J₂ − (J₂J₁⁺)J₁, without the 14×14 projector.
    let j2_hat = j2 - (j2 * j1_pinv) * j1;
    let q2 = dls_pinv(&j2_hat, damping) * (r2_dot - j2 * q1);

    let mut stacked = TaskJacobian::zeros();
    stacked.fixed_rows_mut::<3>(0).copy_from(&j1);
    stacked.fixed_rows_mut::<6>(3).copy_from(&j2);
    let (null_basis, rank, condition) = null_space(&stacked);
    TaskSolution {
        qdot: q1 + q2,
        null_basis,
        rank,
        condition,
    }
}

/// Orthonormal basis of the null space of a 9×14 Jacobian J: the last 5 columns of the full Q of
/// the Householder QR Jᵀ = QR. Also J's numerical rank and a lower bound of its condition number
/// σ_max/σ_min over the 9 task directions, both from R's diagonal (Jᵀ's singular values are R's;
/// for a triangular R, σ_max ≥ max |R_ii| and σ_min ≤ min |R_ii|, and J loses rank exactly when
/// some R_ii vanishes). No heap.
///
/// The reflections are applied to the 5 columns wanted, N = H₁⋯H₉ [0; I₅], not to a 14×14
/// identity (nalgebra's `QR::q_tr_mul` can only form all of Qᵀ): 40 % fewer flops. N equals the
/// basis nalgebra's QR gives up to the sign of each column, to which the controller is blind
/// (its stiffness least squares scales columns by their norms). A symmetric eigendecomposition
/// of the 14×14 JᵀJ, the first version, cost 8× as much; `benches/controller_tick.rs` has the
/// figures.
pub fn null_space(j: &TaskJacobian) -> (NullBasis, usize, f64) {
    const ROWS: usize = 9;
    let mut a = j.transpose(); // 14×9, reduced in place to R
    let mut axes = [CellVector::zeros(); ROWS];
    let mut diag = [0.0f64; ROWS];
    for i in 0..ROWS {
        // The column below (and on) the diagonal; a fixed-size copy keeps the tick off the heap.
        let mut v: CellVector = a.column(i).into_owned();
        v.rows_mut(0, i).fill(0.0);
        let norm = v.norm();
        let alpha = if v[i] >= 0.0 { -norm } else { norm };
        diag[i] = norm;
        v[i] -= alpha;
        let v_norm = v.norm();
        if v_norm == 0.0 {
            continue; // column already reduced (zero)
        }
        v /= v_norm;
        for c in i + 1..ROWS {
            let mut col = a.column_mut(c);
            let d = v.dot(&col);
            col.axpy(-2.0 * d, &v, 1.0);
        }
        axes[i] = v;
    }
    let mut basis = NullBasis::zeros();
    for k in 0..NULL_DIM {
        basis[(ROWS + k, k)] = 1.0;
    }
    for v in axes.iter().rev() {
        for mut col in basis.column_iter_mut() {
            let d = v.dot(&col);
            col.axpy(-2.0 * d, v, 1.0);
        }
    }
    let (max, min) = diag.iter().fold((0.0f64, f64::INFINITY), |(mx, mn), &d| {
        (mx.max(d), mn.min(d))
    });
    let rank = diag.iter().filter(|&&v| v > max * 1e-6).count();
    let condition = if min > 0.0 { max / min } else { f64::INFINITY };
    (basis, rank, condition)
}

/// Twist error of a relative pose, `[p_des − p; log(R_des Rᵀ)]`, both in Σ_obj (the CLIK feedback
/// of the second task).
pub fn relative_pose_error(
    desired: &nalgebra::Isometry3<f64>,
    actual: &nalgebra::Isometry3<f64>,
) -> Vector6 {
    crate::ik::pose_error(desired, actual)
}
