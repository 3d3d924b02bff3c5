//! The stiffness mapping between joint and Cartesian space (paper §II-B) and its metrics.

pub mod ellipse;
pub mod symvec;

use crate::{CELL_DOF, CellMatrix, CellVector, Error, Matrix6, RelativeJacobian, Result, Vector6};

/// Smallest reciprocal condition number of the compliance J_R K⁻¹ J_Rᵀ accepted as invertible.
pub const MIN_RCOND: f64 = 1e-12;

/// Eq. 3: the Cartesian stiffness of the tool relative to the object, in Σ_obj,
/// `K_c = [J_R (K_J − K_g)⁻¹ J_Rᵀ]⁻¹`.
///
/// `k_joint` is the diagonal of K_J (N·m/rad); `k_geometric` is K_g (`None` when the tool wrench
/// is zero, the paper's §II-C assumption). Fails with [`Error::Singular`] when the compliance
/// cannot be inverted (J_R loses rank) or K_J − K_g is singular.
pub fn cartesian_stiffness(
    j_rel: &RelativeJacobian,
    k_joint: &CellVector,
    k_geometric: Option<&CellMatrix>,
) -> Result<Matrix6> {
    let c = cartesian_compliance(j_rel, k_joint, k_geometric)?;
    invert_compliance(&c)
}

/// The compliance C = J_R (K_J − K_g)⁻¹ J_Rᵀ whose inverse is Eq. 3's K_c.
pub fn cartesian_compliance(
    j_rel: &RelativeJacobian,
    k_joint: &CellVector,
    k_geometric: Option<&CellMatrix>,
) -> Result<Matrix6> {
    crate::validate::positive("K_joint", k_joint.as_slice())?;
    let c = match k_geometric {
        None => {
            let inv = k_joint.map(|k| 1.0 / k);
            let mut jk = *j_rel;
            for (i, mut col) in jk.column_iter_mut().enumerate() {
                col *= inv[i];
            }
            jk * j_rel.transpose()
        }
        Some(kg) => {
            let k_eff = CellMatrix::from_diagonal(k_joint) - kg;
            let lu = k_eff.lu();
            let Some(k_inv) = lu.try_inverse() else {
                return Err(Error::Singular {
                    what: "K_J − K_g is not invertible".into(),
                    rcond: 0.0,
                });
            };
            j_rel * k_inv * j_rel.transpose()
        }
    };
    Ok(c)
}

/// Inverts a symmetric compliance, rejecting near-singular ones.
///
/// The reciprocal condition number is the Frobenius one, 1/(‖C‖_F ‖C⁻¹‖_F): never above the
/// 2-norm rcond and at most 6× below it, so the [`MIN_RCOND`] guard errs on the safe side, and it
/// comes from the Cholesky inverse the result needs anyway (an eigen-decomposition here was a
/// tenth of the controller tick).
pub fn invert_compliance(c: &Matrix6) -> Result<Matrix6> {
    let c = (c + c.transpose()) * 0.5;
    let k = c
        .cholesky()
        .ok_or_else(|| Error::Singular {
            what: "J_R K⁻¹ J_Rᵀ is not positive definite (J_R has lost rank)".into(),
            rcond: 0.0,
        })?
        .inverse();
    let rcond = 1.0 / (c.norm() * k.norm());
    if rcond.is_nan() || rcond <= MIN_RCOND {
        return Err(Error::Singular {
            what: "J_R K⁻¹ J_Rᵀ cannot be inverted (J_R has lost rank)".into(),
            rcond,
        });
    }
    Ok((k + k.transpose()) * 0.5)
}

/// K_g = ∂(J_Rᵀ F)/∂q (Eq. 3): column k is (∂J_R/∂q_k)ᵀ F, for a wrench F `[f; τ]` acting on the
/// tool, expressed in Σ_obj and held constant in Σ_obj.
pub fn geometric_stiffness(
    dj_rel: &[RelativeJacobian; CELL_DOF],
    wrench_obj: &Vector6,
) -> CellMatrix {
    let mut kg = CellMatrix::zeros();
    for (k, dj) in dj_rel.iter().enumerate() {
        kg.set_column(k, &(dj.transpose() * wrench_obj));
    }
    kg
}

/// Section III's normalised stiffness error e_K = ‖K_c − K_des‖_F / ‖K_des‖_F (all 36 entries,
/// i.e. all 21 independent elements with the off-diagonals counted twice).
pub fn stiffness_error(k_c: &Matrix6, k_des: &Matrix6) -> f64 {
    (k_c - k_des).norm() / k_des.norm()
}
