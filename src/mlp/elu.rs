//! ELU with a polynomial `exp`, written so the compiler vectorizes it (libm
//! `exp` alone cost 1-2 us per forward here).

const LOG2E: f32 = core::f32::consts::LOG2_E;
// ln 2 split in a high part exact in f32 and a low remainder (Cody-Waite).
const LN2_HI: f32 = 0.693_359_4;
const LN2_LO: f32 = -2.121_944_4e-4;
// 1.5 * 2^23: adding it rounds to an integer held in the low mantissa bits.
const ROUND_MAGIC: f32 = 12_582_912.0;

/// `exp(x)` for `x` in [-87, 0]; relative error below 2e-7 there.
#[inline(always)]
fn exp_neg(x: f32) -> f32 {
    let x = x.max(-87.0);
    // Plain mul/add (no fused ops): every SIMD path and the portable one give
    // bit-identical results, and the portable build never calls a soft fma.
    let t = x * LOG2E + ROUND_MAGIC;
    let n = t - ROUND_MAGIC;
    let r = (x - n * LN2_HI) - n * LN2_LO;
    // Taylor to degree 6 on |r| <= ln2/2 (error ~2e-8 relative).
    let p = 1.0 / 720.0;
    let p = p * r + 1.0 / 120.0;
    let p = p * r + 1.0 / 24.0;
    let p = p * r + 1.0 / 6.0;
    let p = p * r + 0.5;
    let p = p * r + 1.0;
    let p = p * r + 1.0;
    p * exp2_of_rounded(t)
}

/// `2^n` for the integer `n` that `t = x * LOG2E + ROUND_MAGIC` holds in its
/// low mantissa bits (the range reduction of both `exp`s).
#[inline(always)]
fn exp2_of_rounded(t: f32) -> f32 {
    let bits = (t.to_bits() as i32).wrapping_sub(ROUND_MAGIC.to_bits() as i32);
    f32::from_bits(((bits + 127) << 23) as u32)
}

/// ELU (alpha 1) of one value.
#[inline(always)]
pub fn elu(x: f32) -> f32 {
    elu_with(x, exp_neg)
}

/// ELU of `x` with `exp_neg` for the negative side.
#[inline(always)]
fn elu_with(x: f32, exp_neg: impl Fn(f32) -> f32) -> f32 {
    let e = exp_neg(x.min(0.0)) - 1.0;
    // Two selects so a NaN input stays NaN (the caller's finiteness check
    // must see it) while the whole thing still vectorizes.
    if x > 0.0 {
        x
    } else if x <= 0.0 {
        e
    } else {
        x
    }
}

/// ELU in place over a slice.
#[inline(always)]
pub fn elu_in_place(xs: &mut [f32]) {
    for x in xs {
        *x = elu(*x);
    }
}

/// `exp(x)` for `x` in [-87, 0] to 5e-5 relative: one-constant range
/// reduction and a degree-4 polynomial, 8 fewer operations than
/// [`exp_neg`].
#[inline(always)]
fn exp_neg_coarse(x: f32) -> f32 {
    let x = x.max(-87.0);
    let t = x * LOG2E + ROUND_MAGIC;
    let n = t - ROUND_MAGIC;
    let r = x - n * core::f32::consts::LN_2;
    // Taylor to degree 4 on |r| <= ln2/2: error below r^5/120 = 4.2e-5.
    let p = 1.0 / 24.0;
    let p = p * r + 1.0 / 6.0;
    let p = p * r + 0.5;
    let p = p * r + 1.0;
    let p = p * r + 1.0;
    p * exp2_of_rounded(t)
}

/// ELU with an `exp` good to 5e-5, for the int8 and bf16 kernels: their
/// next step rounds the activations to 8 bits (int8: a step of 1/255 of the
/// layer's range; bf16: 2^-8 relative), so [`elu`]'s 2e-7 buys nothing,
/// and ELU was a fifth of an int8 forward.
#[inline(always)]
pub fn elu_coarse(x: f32) -> f32 {
    elu_with(x, exp_neg_coarse)
}

/// [`elu_coarse`] in place over a slice.
#[inline(always)]
pub fn elu_coarse_in_place(xs: &mut [f32]) {
    for x in xs {
        *x = elu_coarse(*x);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_libm_over_the_range() {
        let mut worst = 0.0f64;
        let mut x = -90.0f32;
        while x < 10.0 {
            let want = if x > 0.0 { x as f64 } else { (x as f64).exp_m1() };
            let got = elu(x) as f64;
            worst = worst.max((got - want).abs());
            x += 0.001;
        }
        assert!(worst < 2e-7, "worst abs error {worst}");
    }

    #[test]
    fn coarse_matches_libm_to_its_stated_bound() {
        let mut worst = 0.0f64;
        let mut x = -90.0f32;
        while x < 10.0 {
            let want = if x > 0.0 { x as f64 } else { (x as f64).exp_m1() };
            worst = worst.max((elu_coarse(x) as f64 - want).abs());
            x += 0.001;
        }
        assert!(worst < 5e-5, "worst abs error {worst}");
        assert!(worst > 1e-7, "coarser than the exact one, as stated ({worst})");
        assert_eq!(elu_coarse(0.0), 0.0);
        assert_eq!(elu_coarse(2.5), 2.5);
        assert_eq!(elu_coarse(-1000.0), -1.0);
        assert!(elu_coarse(f32::NAN).is_nan());
    }

    #[test]
    fn edge_values() {
        assert_eq!(elu(0.0), 0.0);
        assert_eq!(elu(3.5), 3.5);
        assert_eq!(elu(-1000.0), -1.0);
        assert_eq!(elu(f32::NEG_INFINITY), -1.0);
        assert!(elu(f32::NAN).is_nan());
    }
}
