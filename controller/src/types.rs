//! Fixed-size aliases: the cell is two 7-DoF arms, so every hot-path quantity lives on the stack.

use nalgebra::{SMatrix, SVector};

/// Degrees of freedom of one arm (KUKA LWR 4+).
pub const ARM_DOF: usize = 7;
/// Degrees of freedom of the dual-arm cell, `q = [q_A; q_B]`.
pub const CELL_DOF: usize = 2 * ARM_DOF;
/// Independent elements of a symmetric 6×6 matrix (the paper's vec operator).
pub const SYM6_LEN: usize = 21;

/// Joint vector of one arm (rad, rad/s, N·m/rad, … depending on use).
pub type ArmVector = SVector<f64, ARM_DOF>;
/// Joint vector of the cell, arm A's 7 joints then arm B's 7.
pub type CellVector = SVector<f64, CELL_DOF>;
/// Geometric Jacobian of one arm, rows `[linear; angular]`.
pub type ArmJacobian = SMatrix<f64, 6, ARM_DOF>;
/// Relative Jacobian J_R (Eq. 1), rows `[linear; angular]` in Σ_obj, columns `[q_A; q_B]`.
pub type RelativeJacobian = SMatrix<f64, 6, CELL_DOF>;
/// A square matrix over the cell's joints (K_J, K_g, projectors).
pub type CellMatrix = SMatrix<f64, CELL_DOF, CELL_DOF>;
/// A 6×6 Cartesian stiffness or compliance, blocks `[[trans, coupling], [coupling', rot]]`.
pub type Matrix6 = nalgebra::Matrix6<f64>;
/// A twist `[v; ω]` or a wrench `[f; τ]`.
pub type Vector6 = nalgebra::Vector6<f64>;
/// vec{K} of a symmetric 6×6 matrix.
pub type SymVec = SVector<f64, SYM6_LEN>;
