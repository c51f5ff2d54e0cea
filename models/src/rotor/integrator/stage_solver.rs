//! The linear stage solve of a Rosenbrock step, (g I - J) k = b with g = 1/(gamma h), by the
//! block structure of the plant's Jacobian.

use super::{Mat, NY, Y};

/// The stage matrix (I/(gamma h) - J) of a Rosenbrock step, solved through a 3x3 Schur
/// complement: the Jacobian is [[0, I], [P, V]] in (position, velocity) blocks (x' = v exactly),
/// so (g I - J)(a, b) = (r1, r2) gives (g I - V - P/g) b = r2 + P r1 / g and a = (r1 + b) / g.
/// Solving for the velocity increments b (not the positions) keeps a velocity that no force
/// changes exactly unchanged (a free spin stays bit-exact). The 3x3 inverse is formed once per
/// step; each stage solve is then two 3x3 products.
pub(super) struct StageSolver {
    ig: f64,
    /// P / g.
    pg: [[f64; 3]; 3],
    /// (g I - V - P/g)^-1.
    inv: [[f64; 3]; 3],
}

impl StageSolver {
    /// The solver for (g I - J); `None` if the 3x3 block is singular (or overflows).
    pub(super) fn new(jac: &Mat, g: f64) -> Option<StageSolver> {
        debug_assert!((0..3).all(|r| (0..6).all(|c| jac[r][c] == if c == r + 3 { 1.0 } else { 0.0 })));
        let ig = 1.0 / g;
        let mut pg = [[0.0; 3]; 3];
        let mut m = [[0.0; 3]; 3];
        for r in 0..3 {
            for c in 0..3 {
                pg[r][c] = jac[3 + r][c] * ig;
                m[r][c] = -jac[3 + r][3 + c] - pg[r][c];
            }
            m[r][r] += g;
        }
        let cof = |r: usize, c: usize| {
            let (r1, r2) = ((r + 1) % 3, (r + 2) % 3);
            let (c1, c2) = ((c + 1) % 3, (c + 2) % 3);
            m[r1][c1] * m[r2][c2] - m[r1][c2] * m[r2][c1]
        };
        let det = m[0][0] * cof(0, 0) + m[0][1] * cof(0, 1) + m[0][2] * cof(0, 2);
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let id = 1.0 / det;
        // inverse = adjugate / det; adj[r][c] = cofactor(c, r).
        let inv = std::array::from_fn(|r| std::array::from_fn(|c| cof(c, r) * id));
        Some(StageSolver { ig, pg, inv })
    }

    /// Solves (g I - J) k = b for the six mechanical rows; the quadratures (rows 6, 7, which do
    /// not feed back) follow by substitution: g k_r = b_r + J_r k.
    #[inline]
    pub(super) fn solve(&self, jac: &Mat, b: &Y) -> Y {
        let mut rhs = [0.0; 3];
        for r in 0..3 {
            rhs[r] = b[3 + r] + self.pg[r][0] * b[0] + self.pg[r][1] * b[1] + self.pg[r][2] * b[2];
        }
        let mut o = [0.0; NY];
        for r in 0..3 {
            let v = self.inv[r][0] * rhs[0] + self.inv[r][1] * rhs[1] + self.inv[r][2] * rhs[2];
            o[3 + r] = v;
            o[r] = (b[r] + v) * self.ig;
        }
        for r in 6..NY {
            let mut s = b[r];
            for c in 0..6 {
                s += jac[r][c] * o[c];
            }
            o[r] = s * self.ig;
        }
        o
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Gaussian elimination with partial pivoting on the full 8x8 stage matrix (g I - J).
    fn dense_solve(jac: &Mat, g: f64, b: &Y) -> Y {
        let mut a = [[0.0; NY + 1]; NY];
        for r in 0..NY {
            for c in 0..6 {
                a[r][c] = -jac[r][c];
            }
            a[r][r] += g;
            a[r][NY] = b[r];
        }
        for k in 0..NY {
            let p = (k..NY).max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs())).expect("rows");
            a.swap(k, p);
            for r in k + 1..NY {
                let l = a[r][k] / a[k][k];
                for c in k..=NY {
                    a[r][c] -= l * a[k][c];
                }
            }
        }
        let mut x = [0.0; NY];
        for k in (0..NY).rev() {
            let s: f64 = (k + 1..NY).map(|c| a[k][c] * x[c]).sum();
            x[k] = (a[k][NY] - s) / a[k][k];
        }
        x
    }

    /// The Schur-complement stage solve against Gaussian elimination on the whole matrix, for
    /// Jacobians of the plant's block shape: soft and pin-stiff contacts, short and long steps.
    #[test]
    fn stage_solver_matches_gaussian_elimination() {
        for stiff in [2e2, 4e7, 3.3e9] {
            let mut jac: Mat = [[0.0; 6]; NY];
            for r in 0..3 {
                jac[r][3 + r] = 1.0;
            }
            for r in 3..NY {
                for c in 0..6 {
                    jac[r][c] = ((r * 7 + c * 3) % 5) as f64 - 2.0;
                }
            }
            jac[3][0] -= stiff;
            jac[4][1] -= 0.5 * stiff;
            jac[5][4] -= 4e6; // friction: slip couples vy into omega
            for g in [3.0, 4e2, 1e6] {
                let st = StageSolver::new(&jac, g).expect("regular");
                let b = [1.0, -2.0, 3.0, 0.5, -1.5, 2.5, 0.7, -0.3];
                let k = st.solve(&jac, &b);
                let k_ref = dense_solve(&jac, g, &b);
                for group in [0..3, 3..6, 6..8] {
                    let scale = k_ref[group.clone()].iter().fold(0.0f64, |m, v| m.max(v.abs()));
                    for r in group {
                        assert!(
                            (k[r] - k_ref[r]).abs() <= 1e-10 * scale,
                            "stiffness {stiff:e}, g {g}, row {r}: {:e} vs {:e}",
                            k[r],
                            k_ref[r]
                        );
                    }
                }
            }
        }
    }
}
