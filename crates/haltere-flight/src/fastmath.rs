//! Branch-free `f64` approximations of the three transcendental functions of the blade-element
//! kernel, written once over [`pulp::Simd`] lanes: the kernel calls them on AVX2's four lanes
//! (or on one lane where the CPU has no AVX2), and the scalar functions are the same code on
//! [`pulp::Scalar`].
//!
//! Why here and not a crate: the kernel needs the angle of attack itself (the Sane & Dickinson
//! coefficients are sinusoids of `2.13 alpha` and `2.04 alpha`), so an `atan2` and a sine and
//! cosine per element. `libm`/`std` are scalar calls that block vectorisation; `wide` has
//! vector `atan2` and `sin_cos` but selects its instruction set at compile time (no runtime
//! AVX2 dispatch on a baseline x86-64 build), and no crate we know of offers a vectorised f64
//! `atan2` with a stated error bound on stable Rust. These functions are plain lane
//! arithmetic (selects, `+ - * /` and fused multiply-adds, which are correctly rounded
//! whether the CPU fuses them, as AVX2 machines do, or `f64::mul_add` computes them), so
//! every instruction set gives the same bits.
//!
//! Error bounds, each measured against `libm` over its whole domain in the tests below:
//! - [`atan2_nonneg`]: `|error| <= 4.5e-16` rad (2 ulp of pi/2) for `y, x >= 0`.
//! - [`sin_small`], [`cos_small`]: `|error| <= 4.5e-16` for `|y| <= 1.75`.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};

/// `atan(1/2)` rounded to `f64` (fdlibm `atanhi[0]`; its published digits, kept verbatim).
#[allow(clippy::excessive_precision)]
const ATAN_HALF: f64 = 4.636_476_090_008_060_935_15e-1;

/// Coefficients of fdlibm's `atan` kernel (Sun Microsystems 1993, `s_atan.c`): a minimax
/// polynomial in `z = x^2`, `atan(x) = x - x (z aT0 + z^2 aT1 + ...)`, accurate to below an
/// ulp for `|x| <= 7/16`. The published digits, kept verbatim.
#[allow(clippy::excessive_precision)]
const AT: [f64; 11] = [
    3.333_333_333_333_293_180_27e-1,
    -1.999_999_999_987_648_324_76e-1,
    1.428_571_427_250_346_637_11e-1,
    -1.111_111_040_546_235_578_80e-1,
    9.090_887_133_436_506_561_96e-2,
    -7.691_876_205_044_829_994_95e-2,
    6.661_073_137_387_531_206_69e-2,
    -5.833_570_133_790_573_486_45e-2,
    4.976_877_994_615_932_360_17e-2,
    -3.653_157_274_421_691_552_70e-2,
    1.628_582_011_536_578_236_23e-2,
];

/// `atan2(y, x)` for `y >= 0`, `x >= 0`, not both zero: the angle in `[0, pi/2]`.
///
/// With `t = min / max` in `[0, 1]` the argument is reduced as fdlibm does, to
/// `atan(t) = atan(c) + atan((t - c) / (1 + c t))` for `c = 0, 1/2, 1` on
/// `t < 7/16, < 11/16, <= 1`, so that the polynomial `AT` sees `|z| <= 7/16`; the ratio and
/// the reduction share one division, `z = num / den` with `num`, `den` linear in `min`,
/// `max`. Then `atan2 = pi/2 - atan(t)` when `y > x`. Measured error `<= 4.5e-16` rad.
#[inline(always)]
pub fn atan2_nonneg(y: f64, x: f64) -> f64 {
    atan2_nonneg_lanes(pulp::Scalar, y, x)
}

/// [`atan2_nonneg`] on every lane of `y`, `x`.
#[inline(always)]
pub fn atan2_nonneg_lanes<S: pulp::Simd>(s: S, y: S::f64s, x: S::f64s) -> S::f64s {
    let k = |c: f64| s.splat_f64s(c);
    let swap = s.greater_than_f64s(y, x);
    let mn = s.select_f64s(swap, x, y);
    let mx = s.select_f64s(swap, y, x);
    let lo = s.less_than_f64s(s.mul_f64s(k(16.0), mn), s.mul_f64s(k(7.0), mx));
    let mid = s.less_than_f64s(s.mul_f64s(k(16.0), mn), s.mul_f64s(k(11.0), mx));
    // Outside `lo`: `mid` uses c = 1/2 (scaled by 2), else c = 1.
    let num_mid = s.select_f64s(
        mid,
        s.sub_f64s(s.mul_f64s(k(2.0), mn), mx),
        s.sub_f64s(mn, mx),
    );
    let den_mid = s.select_f64s(
        mid,
        s.add_f64s(s.mul_f64s(k(2.0), mx), mn),
        s.add_f64s(mx, mn),
    );
    let base_mid = s.select_f64s(mid, k(ATAN_HALF), k(FRAC_PI_4));
    let num = s.select_f64s(lo, mn, num_mid);
    let den = s.select_f64s(lo, mx, den_mid);
    let base = s.select_f64s(lo, k(0.0), base_mid);
    let z = s.div_f64s(num, den);
    let z2 = s.mul_f64s(z, z);
    let w = s.mul_f64s(z2, z2);
    // Horner in w over the even and the odd coefficients, as fdlibm splits them.
    let horner = |coeffs: &[f64]| {
        let mut p = k(coeffs[coeffs.len() - 1]);
        for &c in coeffs[..coeffs.len() - 1].iter().rev() {
            p = s.mul_add_f64s(w, p, k(c));
        }
        p
    };
    let even = [AT[0], AT[2], AT[4], AT[6], AT[8], AT[10]];
    let odd = [AT[1], AT[3], AT[5], AT[7], AT[9]];
    let s1 = s.mul_f64s(z2, horner(&even));
    let s2 = s.mul_f64s(w, horner(&odd));
    let at = s.add_f64s(base, s.negate_mul_add_f64s(z, s.add_f64s(s1, s2), z));
    s.select_f64s(swap, s.sub_f64s(k(FRAC_PI_2), at), at)
}

/// `1 / n!` for `n = 0..=23`.
const INV_FACTORIAL: [f64; 24] = {
    let mut c = [1.0; 24];
    let mut n = 1;
    while n < 24 {
        c[n] = c[n - 1] / n as f64;
        n += 1;
    }
    c
};

/// The alternating Horner sum `c[first] - z (c[first + 2] - z (... c[last]))` over every
/// second inverse factorial.
#[inline(always)]
fn alternating<S: pulp::Simd>(s: S, z: S::f64s, first: usize, last: usize) -> S::f64s {
    let c = &INV_FACTORIAL;
    let mut p = s.splat_f64s(c[last]);
    let mut n = last;
    while n > first {
        n -= 2;
        p = s.negate_mul_add_f64s(z, p, s.splat_f64s(c[n]));
    }
    p
}

/// `sin(y)` for `|y| <= 1.75`: the Taylor polynomial through `y^21`.
///
/// The first omitted term bounds the truncation, `1.75^23 / 23! = 1.5e-17`; the alternating
/// Horner sum rounds to a few ulp. Measured error `<= 4.5e-16`.
#[inline(always)]
pub fn sin_small(y: f64) -> f64 {
    sin_small_lanes(pulp::Scalar, y)
}

/// [`sin_small`] on every lane.
#[inline(always)]
pub fn sin_small_lanes<S: pulp::Simd>(s: S, y: S::f64s) -> S::f64s {
    s.mul_f64s(y, alternating(s, s.mul_f64s(y, y), 1, 21))
}

/// `cos(y)` for `|y| <= 1.75`: the Taylor polynomial through `y^22`.
///
/// The first omitted term bounds the truncation, `1.75^24 / 24! = 1.1e-18`. Measured error
/// `<= 4.5e-16`.
#[inline(always)]
pub fn cos_small(y: f64) -> f64 {
    cos_small_lanes(pulp::Scalar, y)
}

/// [`cos_small`] on every lane.
#[inline(always)]
pub fn cos_small_lanes<S: pulp::Simd>(s: S, y: S::f64s) -> S::f64s {
    alternating(s, s.mul_f64s(y, y), 0, 22)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The largest absolute error against libm over `n + 1` evenly spaced points of
    /// `[lo, hi]`.
    fn max_error(lo: f64, hi: f64, n: usize, f: impl Fn(f64) -> (f64, f64)) -> f64 {
        (0..=n)
            .map(|k| {
                let (ours, libm) = f(lo + (hi - lo) * k as f64 / n as f64);
                (ours - libm).abs()
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn atan2_is_within_its_bound_over_the_quadrant() {
        // The whole domain is the angle in [0, pi/2]: sweep it densely (2e6 points, every
        // reduction interval and its edges), on the unit circle and scaled far up and down.
        let mut worst: f64 = 0.0;
        for scale in [1.0, 1e-300, 3.7e5, 1e300] {
            worst = worst.max(max_error(0.0, FRAC_PI_2, 500_000, |th| {
                let (y, x) = (scale * th.sin(), scale * th.cos());
                (atan2_nonneg(y, x), libm::atan2(y, x))
            }));
        }
        // Exact axes and the diagonal.
        assert_eq!(atan2_nonneg(0.0, 1.0), 0.0);
        assert_eq!(atan2_nonneg(1.0, 0.0), FRAC_PI_2);
        assert_eq!(atan2_nonneg(2.0, 2.0), FRAC_PI_4);
        assert!(worst <= 4.5e-16, "atan2 error {worst:e}");
    }

    #[test]
    fn sin_and_cos_are_within_their_bound() {
        let s = max_error(-1.75, 1.75, 1_000_000, |y| (sin_small(y), libm::sin(y)));
        let c = max_error(-1.75, 1.75, 1_000_000, |y| (cos_small(y), libm::cos(y)));
        assert!(s <= 4.5e-16, "sin error {s:e}");
        assert!(c <= 4.5e-16, "cos error {c:e}");
        assert_eq!(sin_small(0.0), 0.0);
        assert_eq!(cos_small(0.0), 1.0);
    }
}
