//! The paper's vec{·}: the 21 independent elements of a symmetric 6×6 matrix.
//!
//! Order: the upper triangle row by row, `(0,0) (0,1) … (0,5) (1,1) … (5,5)`. Off-diagonal
//! elements are weighted by √2 so that `‖vec(A)‖₂ = ‖A‖_F`: a least-squares step on vec then
//! minimises the same norm that e_K measures.

use nalgebra::SMatrix;

use crate::{Matrix6, SYM6_LEN, SymVec};

const SQRT_2: f64 = std::f64::consts::SQRT_2;

/// Row and column of each vec element.
pub const INDEX: [(usize, usize); SYM6_LEN] = {
    let mut out = [(0, 0); SYM6_LEN];
    let mut n = 0;
    let mut i = 0;
    while i < 6 {
        let mut j = i;
        while j < 6 {
            out[n] = (i, j);
            n += 1;
            j += 1;
        }
        i += 1;
    }
    out
};

/// vec{A} of a symmetric matrix (the upper triangle is read).
pub fn sym_vec(a: &Matrix6) -> SymVec {
    SymVec::from_fn(|n, _| {
        let (i, j) = INDEX[n];
        if i == j {
            a[(i, j)]
        } else {
            SQRT_2 * a[(i, j)]
        }
    })
}

/// vec{A·B}, `b_t` = Bᵀ: only the 21 upper-triangle elements [`sym_vec`] reads, each summed over
/// the inner index as nalgebra's product sums it (the first term, then each `a_il·b_lj` added in
/// the order of l), so bit for bit `sym_vec(&(a * b))` at 21/36 of the products.
pub fn sym_vec_of_product<const K: usize>(
    a: &SMatrix<f64, 6, K>,
    b_t: &SMatrix<f64, 6, K>,
) -> SymVec {
    SymVec::from_fn(|n, _| {
        let (i, j) = INDEX[n];
        let mut sum = a[(i, 0)] * b_t[(j, 0)];
        for l in 1..K {
            sum += a[(i, l)] * b_t[(j, l)];
        }
        if i == j { sum } else { SQRT_2 * sum }
    })
}

/// The inverse of [`sym_vec`]: a symmetric matrix.
pub fn sym_unvec(v: &SymVec) -> Matrix6 {
    let mut a = Matrix6::zeros();
    for (n, &(i, j)) in INDEX.iter().enumerate() {
        if i == j {
            a[(i, i)] = v[n];
        } else {
            a[(i, j)] = v[n] / SQRT_2;
            a[(j, i)] = v[n] / SQRT_2;
        }
    }
    a
}
