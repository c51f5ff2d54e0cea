//! Dormand-Prince 8(5,3) for a sliding pin impact: the tableau, the trial step with FSAL and the
//! 7th-order dense output, and the step controller (Hairer-Norsett-Wanner, "Solving ODEs I",
//! II.10, and their dop853 code; the coefficients as SciPy's `dop853_coefficients.py` lists
//! them, printed to 17 digits).
//!
//! Why a third method: inside a 55 us pin impact of the linear law the field is smooth (the onset
//! and release are located) and, while the disc slides on the pin, not stiff. RODAS5 took ~24
//! steps there at rtol 1e-8 (order 5, error bound on the velocity reversal); DOP853 takes ~6, of
//! 15 evaluations each (12 + 3 for the dense output), without a Jacobian or a linear solve. Once
//! the slip comes near zero (a slow disc) the regularised friction is stiff and the impact goes
//! on in RODAS5 (see [`Integrator::slip_stiff`]).

use super::trial::{Angle, Dense, Tol, Trial};
use super::{Integrator, Plant, ERR_FLOOR, NY, SAFETY, Y};

/// Smallest step ratio h / h_new: a step grows at most 6x (the dop853 code's fac2 = 6).
const FAC_MIN: f64 = 1.0 / 6.0;
/// Largest step ratio h / h_new: a step shrinks at most 3x (the dop853 code's fac1 = 0.333).
const FAC_MAX: f64 = 3.0;
/// Stability bound of DOP853 on the negative real axis used by the stiffness test, |h lambda|
/// (the region reaches about 6; half of it leaves room for the rate's growth within a step).
pub(super) const STABLE_H_LAMBDA: f64 = 3.0;

/// Stage coefficients a_ij of the 12 stages (row i, the columns before i).
#[rustfmt::skip]
const A: [[f64; 12]; 12] = [
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.05260015195876773, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.0197250569845379, 0.0591751709536137, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.02958758547680685, 0.0, 0.08876275643042054, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.2413651341592667, 0.0, -0.8845494793282861, 0.924834003261792, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.037037037037037035, 0.0, 0.0, 0.17082860872947386, 0.12546768756682242, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.037109375, 0.0, 0.0, 0.17025221101954405, 0.06021653898045596, -0.017578125, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.03709200011850479, 0.0, 0.0, 0.17038392571223998, 0.10726203044637328, -0.015319437748624402, 0.008273789163814023, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.6241109587160757, 0.0, 0.0, -3.3608926294469414, -0.868219346841726, 27.59209969944671, 20.154067550477894, -43.48988418106996, 0.0, 0.0, 0.0, 0.0],
    [0.47766253643826434, 0.0, 0.0, -2.4881146199716677, -0.590290826836843, 21.230051448181193, 15.279233632882423, -33.28821096898486, -0.020331201708508627, 0.0, 0.0, 0.0],
    [-0.9371424300859873, 0.0, 0.0, 5.186372428844064, 1.0914373489967295, -8.149787010746927, -18.52006565999696, 22.739487099350505, 2.4936055526796523, -3.0467644718982196, 0.0, 0.0],
    [2.273310147516538, 0.0, 0.0, -10.53449546673725, -2.0008720582248625, -17.9589318631188, 27.94888452941996, -2.8589982771350235, -8.87285693353063, 12.360567175794303, 0.6433927460157636, 0.0],
];
/// Weights of the 8th-order solution.
#[rustfmt::skip]
const B: [f64; 12] = [0.054293734116568765, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003, -5.801203960010585, 0.3111643669578199, -0.1521609496625161, 0.20136540080403034, 0.04471061572777259];
/// Error weights of the 5th- (E5) and 3rd-order (E3) estimators over k1..k12 and f(y1).
#[rustfmt::skip]
const E5: [f64; 13] = [0.01312004499419488, 0.0, 0.0, 0.0, 0.0, -1.2251564463762044, -0.4957589496572502, 1.6643771824549864, -0.35032884874997366, 0.3341791187130175, 0.08192320648511571, -0.022355307863886294, 0.0];
#[rustfmt::skip]
const E3: [f64; 13] = [-0.18980075407240762, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003, -5.801203960010585, -0.4226823213237919, -0.1521609496625161, 0.20136540080403034, 0.02265179219836082, 0.0];
/// The three extra stages of the dense output (rows 14-16 of the extended tableau).
#[rustfmt::skip]
const A_EXTRA: [[f64; 16]; 3] = [
    [0.056167502283047954, 0.0, 0.0, 0.0, 0.0, 0.0, 0.25350021021662483, -0.2462390374708025, -0.12419142326381637, 0.15329179827876568, 0.00820105229563469, 0.007567897660545699, -0.008298, 0.0, 0.0, 0.0],
    [0.03183464816350214, 0.0, 0.0, 0.0, 0.0, 0.028300909672366776, 0.053541988307438566, -0.05492374857139099, 0.0, 0.0, -0.00010834732869724932, 0.0003825710908356584, -0.00034046500868740456, 0.1413124436746325, 0.0, 0.0],
    [-0.42889630158379194, 0.0, 0.0, 0.0, 0.0, -4.697621415361164, 7.683421196062599, 4.06898981839711, 0.3567271874552811, 0.0, 0.0, 0.0, -0.0013990241651590145, 2.9475147891527724, -9.15095847217987, 0.0],
];
/// Dense-output coefficients of the 4th to 7th terms.
#[rustfmt::skip]
const D: [[f64; 16]; 4] = [
    [-8.428938276109013, 0.0, 0.0, 0.0, 0.0, 0.5667149535193777, -3.0689499459498917, 2.38466765651207, 2.117034582445028, -0.871391583777973, 2.2404374302607883, 0.6315787787694688, -0.08899033645133331, 18.148505520854727, -9.194632392478356, -4.436036387594894],
    [10.427508642579134, 0.0, 0.0, 0.0, 0.0, 242.28349177525817, 165.20045171727028, -374.5467547226902, -22.113666853125306, 7.733432668472264, -30.674084731089398, -9.332130526430229, 15.697238121770845, -31.139403219565178, -9.35292435884448, 35.81684148639408],
    [19.985053242002433, 0.0, 0.0, 0.0, 0.0, -387.0373087493518, -189.17813819516758, 527.8081592054236, -11.57390253995963, 6.8812326946963, -1.0006050966910838, 0.7777137798053443, -2.778205752353508, -60.19669523126412, 84.32040550667716, 11.99229113618279],
    [-25.69393346270375, 0.0, 0.0, 0.0, 0.0, -154.18974869023643, -231.5293791760455, 357.6391179106141, 93.40532418362432, -37.45832313645163, 104.0996495089623, 29.8402934266605, -43.53345659001114, 96.32455395918828, -39.17726167561544, -149.72683625798564],
];

impl Integrator {
    /// One DOP853 trial step of size `h` from `y0` with f(y0) = `f0`. The dense output's three
    /// extra stages are evaluated only for a step that passes the error test.
    pub(super) fn dop853(&mut self, plant: &Plant, tol: &Tol, a0: &Angle, y0: &Y, f0: &Y, h: f64) -> Trial {
        let mut k = [[0.0; NY]; 16];
        k[0] = *f0;
        for s in 1..12 {
            let yi = self.stage_arg(y0, h, &A[s][..s], &k);
            k[s] = self.fs(plant, a0, &yi);
        }
        let y1 = self.stage_arg(y0, h, &B, &k);
        let (f1, sc1) = self.f_end(plant, &y1);
        k[12] = f1;
        // Hairer's combined estimate: err5^2 / sqrt(err5^2 + 0.01 err3^2), per state scaled by
        // the tolerance (the dop853 code's err, deno).
        let (mut e5, mut e3) = (0.0, 0.0);
        for i in 0..NY {
            let sk = tol.atol[i] + tol.rtol * y0[i].abs().max(y1[i].abs());
            let (mut a5, mut a3) = (0.0, 0.0);
            for j in 0..13 {
                a5 += E5[j] * k[j][i];
                a3 += E3[j] * k[j][i];
            }
            e5 += (a5 / sk) * (a5 / sk);
            e3 += (a3 / sk) * (a3 / sk);
        }
        let den = e5 + 0.01 * e3;
        let err = if den > 0.0 { h.abs() * e5 / (den * NY as f64).sqrt() } else { 0.0 };
        let mut f = [[0.0; NY]; 8];
        if err <= 1.0 && y1.iter().all(|v| v.is_finite()) {
            for (s, a) in A_EXTRA.iter().enumerate() {
                let yi = self.stage_arg(y0, h, &a[..13 + s], &k);
                k[13 + s] = self.fs(plant, a0, &yi);
            }
            for i in 0..NY {
                let dy = y1[i] - y0[i];
                f[0][i] = y0[i];
                f[1][i] = dy;
                f[2][i] = h * f0[i] - dy;
                f[3][i] = 2.0 * dy - h * (f1[i] + f0[i]);
                for (r, d) in D.iter().enumerate() {
                    let mut s = 0.0;
                    for j in 0..16 {
                        s += d[j] * k[j][i];
                    }
                    f[4 + r][i] = h * s;
                }
            }
        }
        Trial { y1, sc1, f1, err, dense: Dense::Dop853(f) }
    }

    /// y0 + h sum_j a_j k_j over the first a.len() stages.
    #[inline(always)]
    fn stage_arg(&self, y0: &Y, h: f64, a: &[f64], k: &[Y; 16]) -> Y {
        let mut o = *y0;
        for i in 0..NY {
            let mut s = 0.0;
            for (aj, kj) in a.iter().zip(k) {
                s += aj * kj[i];
            }
            o[i] += h * s;
        }
        o
    }

    /// DOP853 controller (the dop853 code's, with its default beta = 0): exponent 1/8.
    pub(super) fn dp8_control(&self, h: f64, err: f64, accepted: bool) -> f64 {
        let fac = (err.max(ERR_FLOOR).powf(0.125) / SAFETY).clamp(FAC_MIN, FAC_MAX);
        if accepted {
            self.after_accept(h, h / fac)
        } else {
            h / fac.max(1.0)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::dopri5::tests::{fixed_steps_of, observed_orders, problem, rel_err_to};
    use super::*;

    fn fixed_steps(plant: &Plant, y0: &Y, t_end: f64, n: usize) -> Y {
        fixed_steps_of(Integrator::dop853, plant, y0, t_end, n)
    }

    /// DOP853 at fixed steps: halving the step divides the global error by 2^8; a wrong a_ij
    /// or b_i breaks it.
    #[test]
    fn dop853_converges_with_order_eight() {
        for order in observed_orders(Integrator::dop853, 16) {
            assert!((7.4..8.8).contains(&order), "observed order {order}");
        }
    }

    /// The dense output at s = 0.3 and 0.7 of one step of h has the local error of a 7th-order
    /// formula: it falls by 2^8 when h halves (a wrong d_ij or extra stage breaks it), and the
    /// error estimate falls at least by 2^6 (the combined estimate goes as h^8 where the
    /// 3rd-order part is small and h^6 where it dominates).
    #[test]
    fn dop853_dense_output_is_seventh_order() {
        let (plant, y0) = problem();
        let mut it = Integrator::default();
        let tol = Integrator::tol(0.0, 1.0);
        let f0 = it.f(&plant, &y0);
        let mut local = |h: f64| {
            let tr = it.dop853(&plant, &tol, &Angle::new(y0[2]), &y0, &f0, h);
            let at = |s: f64| -> Y { std::array::from_fn(|i| tr.dense.eval(s, i)) };
            // Scaled by the start (fixed as h changes): vy crosses zero within these steps.
            let e = [0.3, 0.7].map(|s| rel_err_to(&at(s), &fixed_steps(&plant, &y0, s * h, 64), &y0));
            (e[0].max(e[1]), tr.err)
        };
        let errs = [local(0.01), local(0.005), local(0.0025)];
        for w in errs.windows(2) {
            let dense = (w[0].0 / w[1].0).log2();
            assert!((7.3..9.0).contains(&dense), "dense output: h^{dense} ({:e} -> {:e})", w[0].0, w[1].0);
            let est = (w[0].1 / w[1].1).log2();
            assert!(est > 5.5, "estimate: h^{est} ({:e} -> {:e})", w[0].1, w[1].1);
        }
    }
}
