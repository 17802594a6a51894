//! The inference kernels against the naive reference, and the SIMD paths
//! against the portable one.

use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use scoop_toss::mlp::DenseMlp;
use scoop_toss::mlp::bf16::{MlpBf16, has_avx512_bf16};
use scoop_toss::mlp::cpu::Isa;
use scoop_toss::mlp::f32_kernel::MlpF32;
use scoop_toss::mlp::int8::{MlpInt8, QuantizedMlp};

const EXPERT: [usize; 5] = [49, 256, 128, 64, 12];
const META: [usize; 5] = [49, 256, 128, 64, 2];

fn inputs(n: usize, dim: usize, seed: u64) -> Vec<Vec<f32>> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    (0..n).map(|_| (0..dim).map(|_| rng.sample::<f32, _>(StandardNormal)).collect()).collect()
}

/// `|a - b| <= 1e-5 * max(1, |b|)`: 1e-5 relative, with an absolute floor
/// for outputs near zero.
fn assert_close(got: &[f32], want: &[f32], what: &str) {
    for (i, (&g, &w)) in got.iter().zip(want).enumerate() {
        let tol = 1e-5 * w.abs().max(1.0);
        assert!((g - w).abs() <= tol, "{what}: output {i}: {g} vs {w}");
    }
}

#[test]
fn f32_kernels_match_the_reference_on_every_isa() {
    for dims in [&EXPERT[..], &META[..], &[7, 33, 17, 5][..], &[3, 16, 1][..]] {
        let net = DenseMlp::random(dims, 7);
        for isa in Isa::supported() {
            let mlp = MlpF32::with_isa(&net, isa).unwrap();
            let mut scratch = mlp.scratch();
            let mut out = vec![0.0; mlp.out_dim()];
            for x in inputs(50, dims[0], 1) {
                mlp.forward(&x, &mut scratch, &mut out);
                assert_close(&out, &net.forward_reference(&x), &format!("{dims:?} on {isa}"));
            }
        }
    }
}

#[test]
fn f32_simd_paths_agree_with_portable() {
    let net = DenseMlp::random(&EXPERT, 3);
    let portable = MlpF32::with_isa(&net, Isa::Portable).unwrap();
    let (mut sp, mut op) = (portable.scratch(), vec![0.0; 12]);
    for isa in Isa::supported() {
        let mlp = MlpF32::with_isa(&net, isa).unwrap();
        let (mut s, mut o) = (mlp.scratch(), vec![0.0; 12]);
        for x in inputs(50, 49, 2) {
            mlp.forward(&x, &mut s, &mut o);
            portable.forward(&x, &mut sp, &mut op);
            assert_close(&o, &op, &format!("{isa} vs portable"));
        }
    }
}

/// Max and mean absolute error of `forward` against f32 over `n` N(0,1)
/// inputs.
fn error_against_f32(net: &DenseMlp, n: usize, mut forward: impl FnMut(&[f32], &mut [f32])) -> (f32, f32) {
    let f = MlpF32::new(net);
    let mut sf = f.scratch();
    let (mut o, mut of) = (vec![0.0; f.out_dim()], vec![0.0; f.out_dim()]);
    let (mut max, mut sum, mut count) = (0.0f32, 0.0f32, 0);
    for x in inputs(n, net.in_dim(), 9) {
        forward(&x, &mut o);
        f.forward(&x, &mut sf, &mut of);
        for (a, b) in o.iter().zip(&of) {
            max = max.max((a - b).abs());
            sum += (a - b).abs();
            count += 1;
        }
    }
    (max, sum / count as f32)
}

/// Max and mean absolute error of int8 against f32 over `n` N(0,1) inputs.
fn int8_error(net: &DenseMlp, isa: Isa, n: usize) -> (f32, f32) {
    let q = MlpInt8::with_isa(&QuantizedMlp::quantize(net), isa).unwrap();
    let mut s = q.scratch();
    error_against_f32(net, n, |x, o| q.forward(x, &mut s, o))
}

/// The stated int8 bound: on Xavier-initialized 49-256-128-64-12 networks and
/// N(0,1) inputs (outputs of order 1), max abs error < 0.1 and mean < 0.012.
#[test]
fn int8_is_within_the_stated_bound_of_f32() {
    for seed in [1, 2, 3] {
        let net = DenseMlp::random(&EXPERT, seed);
        let (max, mean) = int8_error(&net, Isa::Portable, 500);
        eprintln!("int8 vs f32, seed {seed}: max {max:.4}, mean {mean:.5}");
        assert!(max < 0.1 && mean < 0.012, "max {max}, mean {mean}");
    }
}

#[test]
fn int8_vnni_is_bit_identical_to_portable() {
    int8_isa_is_bit_identical_to_portable(Isa::Avx512Vnni);
}

#[test]
fn int8_avx2_is_bit_identical_to_portable() {
    int8_isa_is_bit_identical_to_portable(Isa::Avx2);
}

/// The `isa` int8 path gives the portable path's bits, also with second
/// digits for hidden inputs and weights.
fn int8_isa_is_bit_identical_to_portable(isa: Isa) {
    if !isa.is_supported() {
        eprintln!("skipped: no {isa} on this CPU");
        return;
    }
    for dims in [&EXPERT[..], &META[..], &[5, 20, 3][..]] {
        let f = DenseMlp::random(dims, 5);
        let mut q2 = QuantizedMlp::quantize(&f);
        for (k, (l, fl)) in q2.layers.iter_mut().zip(&f.layers).enumerate() {
            l.two_digit_input = true;
            if k % 2 == 0 {
                l.add_weight_residual(fl);
            }
        }
        for q in [QuantizedMlp::quantize(&f), q2] {
            assert_int8_paths_agree(&q, isa, inputs(200, dims[0], 4));
        }
    }
}

/// `q` on the `isa` int8 path gives the portable path's bits on `xs`.
fn assert_int8_paths_agree(q: &QuantizedMlp, isa: Isa, xs: Vec<Vec<f32>>) {
    let v = MlpInt8::with_isa(q, isa).unwrap();
    let p = MlpInt8::with_isa(q, Isa::Portable).unwrap();
    assert_eq!(v.isa(), isa);
    let (mut sv, mut sp) = (v.scratch(), p.scratch());
    let (mut ov, mut op) = (vec![0.0; v.out_dim()], vec![0.0; p.out_dim()]);
    for x in xs {
        v.forward(&x, &mut sv, &mut ov);
        p.forward(&x, &mut sp, &mut op);
        assert_eq!(ov, op, "{isa} and portable agree bit for bit");
    }
}

#[test]
fn int8_matches_its_own_dequantized_weights_closely() {
    // With the weights' rounding removed, what is left is the activation
    // quantization: a tighter check that the integer arithmetic is right.
    let q = QuantizedMlp::quantize(&DenseMlp::random(&EXPERT, 11));
    let deq = q.dequantize();
    let (max, _) = int8_error(&deq, Isa::detect(), 200);
    assert!(max < 0.06, "max {max}");
}

#[test]
fn quantization_round_trips_per_channel() {
    let net = DenseMlp::random(&[8, 4], 1);
    let q = QuantizedMlp::quantize(&net);
    for (l, d) in q.layers.iter().zip(&net.layers) {
        for o in 0..l.out_dim {
            let row = &l.weight[o * l.in_dim..(o + 1) * l.in_dim];
            assert_eq!(row.iter().map(|v| v.unsigned_abs()).max(), Some(127), "each channel uses the full range");
            for (&q, &w) in row.iter().zip(&d.weight[o * l.in_dim..]) {
                assert!((q as f32 * l.scale[o] - w).abs() <= l.scale[o] * 0.5 + 1e-7);
            }
        }
    }
}

#[test]
fn zero_and_constant_inputs_are_handled() {
    let net = DenseMlp::random(&EXPERT, 2);
    let q = MlpInt8::new(&QuantizedMlp::quantize(&net));
    let f = MlpF32::new(&net);
    for x in [vec![0.0; 49], vec![3.0; 49], vec![-2.0; 49]] {
        let (mut sq, mut sf) = (q.scratch(), f.scratch());
        let (mut oq, mut of) = (vec![0.0; 12], vec![0.0; 12]);
        q.forward(&x, &mut sq, &mut oq);
        f.forward(&x, &mut sf, &mut of);
        for (a, b) in oq.iter().zip(&of) {
            assert!((a - b).abs() < 0.1, "{a} vs {b}");
        }
    }
}

#[test]
fn non_finite_input_gives_non_finite_output() {
    // The controller's fault check relies on NaN reaching the output.
    let net = DenseMlp::random(&EXPERT, 2);
    let f = MlpF32::new(&net);
    let mut x = vec![0.1f32; 49];
    x[10] = f32::NAN;
    let (mut s, mut o) = (f.scratch(), vec![0.0; 12]);
    f.forward(&x, &mut s, &mut o);
    assert!(o.iter().any(|v| !v.is_finite()));
    for isa in Isa::supported() {
        let q = MlpInt8::with_isa(&QuantizedMlp::quantize(&net), isa).unwrap();
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            x[10] = bad;
            let mut s = q.scratch();
            q.forward(&x, &mut s, &mut o);
            assert!(o.iter().all(|v| v.is_nan()), "int8 on {isa} with {bad}: {o:?}");
        }
    }
}

/// Max and mean absolute error of bf16 (on `isa`) against f32 over `n`
/// N(0,1) inputs.
fn bf16_error(net: &DenseMlp, isa: Isa, n: usize) -> (f32, f32) {
    let b = MlpBf16::with_isa(net, isa).unwrap();
    let mut s = b.scratch();
    error_against_f32(net, n, |x, o| b.forward(x, &mut s, o))
}

/// The stated bf16 bound, on the same networks and inputs as int8's:
/// max abs error < 0.03 and mean < 0.004 (about 3x tighter than int8).
#[test]
fn bf16_is_within_the_stated_bound_of_f32() {
    for seed in [1, 2, 3] {
        let net = DenseMlp::random(&EXPERT, seed);
        let (max, mean) = bf16_error(&net, Isa::Portable, 500);
        let (max8, mean8) = int8_error(&net, Isa::Portable, 500);
        eprintln!("bf16 vs f32, seed {seed}: max {max:.4}, mean {mean:.5} (int8: {max8:.4}, {mean8:.5})");
        assert!(max < 0.03 && mean < 0.004, "max {max}, mean {mean}");
        assert!(mean < mean8, "bf16 is closer to f32 than int8");
    }
}

#[test]
fn bf16_native_agrees_with_portable() {
    if !has_avx512_bf16() {
        eprintln!("skipped: no AVX512-BF16 on this CPU");
        assert!(MlpBf16::with_isa(&DenseMlp::random(&META, 1), Isa::Avx512).is_err());
        return;
    }
    for dims in [&EXPERT[..], &META[..], &[5, 20, 3][..], &[7, 33, 17, 5][..]] {
        let net = DenseMlp::random(dims, 5);
        let v = MlpBf16::with_isa(&net, Isa::Avx512).unwrap();
        let p = MlpBf16::with_isa(&net, Isa::Portable).unwrap();
        assert!(v.is_native() && !p.is_native());
        let (mut sv, mut sp) = (v.scratch(), p.scratch());
        let (mut ov, mut op) = (vec![0.0; v.out_dim()], vec![0.0; p.out_dim()]);
        for x in inputs(200, dims[0], 4) {
            v.forward(&x, &mut sv, &mut ov);
            p.forward(&x, &mut sp, &mut op);
            // Exact products, but the f32 sums differ in order; where a sum
            // sits on a bf16 rounding boundary, the next layer's input then
            // differs by one bf16 step (2^-8 relative).
            for (i, (&a, &b)) in ov.iter().zip(&op).enumerate() {
                assert!((a - b).abs() <= 2e-3 * b.abs().max(1.0), "bf16 {dims:?} output {i}: {a} vs {b}");
            }
        }
    }
}

#[test]
fn bf16_is_exact_on_weights_and_inputs_that_bf16_holds() {
    // Eighths and quarters survive the rounding, so one bf16 layer must then
    // equal the f64 reference to f32 summation error.
    let mut layer = DenseMlp::random(&[9, 32], 3);
    let l = &mut layer.layers[0];
    for v in l.weight.iter_mut().chain(&mut l.bias) {
        *v = (*v * 8.0).round() / 8.0;
    }
    let x: Vec<f32> = (0..9).map(|i| i as f32 * 0.25 - 1.0).collect();
    for isa in [Isa::Portable, Isa::Avx512] {
        let Ok(b) = MlpBf16::with_isa(&layer, isa) else { continue };
        let mut o = vec![0.0; 32];
        b.forward(&x, &mut b.scratch(), &mut o);
        assert_close(&o, &layer.forward_reference(&x), &format!("bf16 one layer on {isa}"));
    }
}

#[test]
fn bf16_policies_need_f32_files() {
    use scoop_toss::model::{Model, ModelMeta, Role, Weights};
    use scoop_toss::policy::{PolicyNetwork, Precision};
    let net = DenseMlp::random(&EXPERT, 1);
    let f = Model { meta: ModelMeta::contract(Role::Approach, "test"), weights: Weights::F32(net.clone()) };
    let q = Model { weights: Weights::Int8(QuantizedMlp::quantize(&net)), ..f.clone() };
    let p = PolicyNetwork::with_precision(&f, Role::Approach, Precision::Bf16).unwrap();
    assert_eq!(p.describe().0, "bf16");
    assert!(p.weight_bytes() < PolicyNetwork::new(&f, Role::Approach).unwrap().weight_bytes() * 6 / 10);
    let e = PolicyNetwork::with_precision(&q, Role::Approach, Precision::Bf16).unwrap_err().to_string();
    assert!(e.contains("bf16") && e.contains("int8"), "{e}");
    assert!(PolicyNetwork::with_precision(&q, Role::Approach, Precision::F32).is_err());
    assert!(PolicyNetwork::with_precision(&q, Role::Approach, Precision::Int8).is_ok());
}

#[test]
fn bf16_non_finite_input_gives_non_finite_output() {
    let net = DenseMlp::random(&EXPERT, 2);
    for isa in [Isa::Portable, Isa::Avx512] {
        let Ok(b) = MlpBf16::with_isa(&net, isa) else { continue };
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let mut x = vec![0.1f32; 49];
            x[10] = bad;
            let (mut s, mut o) = (b.scratch(), vec![0.0; 12]);
            b.forward(&x, &mut s, &mut o);
            assert!(o.iter().any(|v| !v.is_finite()), "bf16 on {isa} with {bad}: {o:?}");
        }
    }
}

/// One hidden unit far wider than the rest (as in the shipped scoop_toss
/// clone's third layer input) leaves the others a few u8 steps; a second
/// digit on that layer's input brings int8 back near its weights-only
/// error, on both kernels alike.
#[test]
fn a_second_digit_on_a_wide_hidden_input_restores_precision() {
    let mut net = DenseMlp::random(&EXPERT, 21);
    // Unit 0 of the second layer's output: 200 times the others, its
    // weights into the third layer 1/200 (its effect on the output as
    // before; only the range it gives that input changes).
    let l = &mut net.layers[1];
    for w in &mut l.weight[..l.in_dim] {
        *w *= 200.0;
    }
    let l = &mut net.layers[2];
    for o in 0..l.out_dim {
        l.weight[o * l.in_dim] /= 200.0;
    }
    let one = QuantizedMlp::quantize(&net);
    let mut two = one.clone();
    two.layers[2].two_digit_input = true;
    let deq = one.dequantize();
    let err = |q: &QuantizedMlp, isa: Isa| {
        let k = MlpInt8::with_isa(q, isa).unwrap();
        let mut s = k.scratch();
        error_against_f32(&deq, 300, |x, o| k.forward(x, &mut s, o))
    };
    let (e1, e2) = (err(&one, Isa::Portable).1, err(&two, Isa::Portable).1);
    eprintln!("mean error against the dequantized weights: one digit {e1:.5}, two digits {e2:.5}");
    assert!(e2 < 0.3 * e1, "one digit {e1}, two digits {e2}");
    for isa in [Isa::Avx512Vnni, Isa::Avx2].into_iter().filter(|i| i.is_supported()) {
        assert_int8_paths_agree(&two, isa, inputs(50, 49, 4));
    }
}

/// A layer whose rows each hold a few weights far larger than the rest (as
/// DART refits of the scoop_toss clone grew in its third layer) leaves the
/// rest a few int8 steps; a second digit for that layer's weights brings
/// int8 back near the f32 network, on both kernels alike.
#[test]
fn a_second_weight_digit_on_a_layer_with_a_few_large_weights_restores_precision() {
    let mut net = DenseMlp::random(&EXPERT, 22);
    let l = &mut net.layers[2];
    for o in 0..l.out_dim {
        l.weight[o * l.in_dim + o % l.in_dim] *= 40.0;
    }
    let one = QuantizedMlp::quantize(&net);
    let mut two = one.clone();
    two.layers[2].add_weight_residual(&net.layers[2]);
    assert_eq!(one.weight_digits(), [1, 1, 1, 1]);
    assert_eq!(two.weight_digits(), [1, 1, 2, 1]);
    // The dequantized weights of two digits sit within half a residual
    // step of the f32 ones.
    let (deq, f) = (&two.dequantize().layers[2], &net.layers[2]);
    for (n, (a, b)) in deq.weight.iter().zip(&f.weight).enumerate() {
        let step = two.layers[2].scale[n / f.in_dim] / 127.0;
        assert!((a - b).abs() <= 0.51 * step, "weight {n}: {a} against {b}, step {step}");
    }
    let err = |q: &QuantizedMlp, isa: Isa| {
        let k = MlpInt8::with_isa(q, isa).unwrap();
        let mut s = k.scratch();
        error_against_f32(&net, 300, |x, o| k.forward(x, &mut s, o))
    };
    let (e1, e2) = (err(&one, Isa::Portable).1, err(&two, Isa::Portable).1);
    eprintln!("mean error against f32: one weight digit {e1:.5}, two {e2:.5}");
    assert!(e2 < 0.7 * e1, "one digit {e1}, two digits {e2}");
    for isa in [Isa::Avx512Vnni, Isa::Avx2].into_iter().filter(|i| i.is_supported()) {
        assert_int8_paths_agree(&two, isa, inputs(50, 49, 5));
    }
}
