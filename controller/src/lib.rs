//! # cdsim-controller
//!
//! The CDS/CMS dual-arm stiffness controller of Ajoudani et al., *Natural Redundancy Resolution in
//! Dual-Arm Manipulation using Configuration Dependent Stiffness (CDS) Control*, as pure math on
//! nalgebra. It takes joint states and returns joint commands, so the same code runs against the
//! rapier simulation in `cdsim` or a real pair of KUKA LWR 4+ arms; it never depends on a simulator.
//!
//! ## Conventions (stated once, used everywhere)
//!
//! * **SI units**: metres, radians, newtons, newton-metres, seconds. Joint stiffness in N·m/rad,
//!   translational Cartesian stiffness in N/m, rotational in N·m/rad.
//! * **Poses** are [`Isometry3<f64>`](nalgebra::Isometry3) named `t_<to>_<from>`: `t_world_flange`
//!   maps coordinates in the flange frame to coordinates in the world frame (`p_world =
//!   t_world_flange * p_flange`).
//! * **Twists and wrenches are 6-vectors with rows `[linear; angular]`**: `[vx, vy, vz, wx, wy, wz]`
//!   and `[fx, fy, fz, tx, ty, tz]`. Jacobians follow the same row order. A Jacobian's name says the
//!   point and the frame its rows are expressed in (`j_base_flange`: flange origin, base frame).
//! * **Joint order** of the dual-arm vector `q ∈ R¹⁴`: arm A (holds the object) joints 1–7, then
//!   arm B (holds the tool) joints 1–7.
//! * **Relative motion** (paper Eq. 1): `v = J_R q̇` is the twist of the tool frame Σ_T relative to
//!   the object frame Σ_obj, expressed in Σ_obj: linear = d/dt of the tool origin's coordinates in
//!   Σ_obj, angular = R_obj^T (ω_T − ω_obj).
//!
//! ## Map from the paper to the code
//!
//! | paper | code |
//! |---|---|
//! | Eq. 1, relative Jacobian J_R | [`dual_arm::DualArmCell::state`], [`dual_arm::relative_jacobian`] |
//! | ∂J_R/∂q (Eq. 4's dJ_R/dq) | [`dual_arm::DualArmCell::relative_jacobian_derivatives`] |
//! | Eq. 3, K_c = [J_R (K_J − K_g)⁻¹ J_Rᵀ]⁻¹ | [`stiffness::cartesian_stiffness`] |
//! | K_g = ∂(J_Rᵀ F)/∂q | [`stiffness::geometric_stiffness`] |
//! | vec{·} of a symmetric 6×6 (21 elements) | [`stiffness::symvec::sym_vec`] |
//! | e_K (section III) | [`stiffness::stiffness_error`] |
//! | projected ellipses α_max, α_min, φ (section III) | [`stiffness::ellipse::plane_ellipses`] |

pub mod cds;
pub mod chain;
pub mod cms;
pub mod controller;
pub mod dual_arm;
pub mod error;
pub mod ik;
pub mod kinematics;
pub mod stiffness;
pub mod task_priority;
pub mod types;
pub mod validate;

pub use chain::{JointLimits, RevoluteJoint, SerialChain};
pub use dual_arm::{DualArmCell, DualArmState};
pub use error::{Error, Result};
pub use kinematics::ChainState;
pub use types::*;
