//! Peer inference engines for the comparison benches: the same [`DenseMlp`]
//! run through tract (as an ONNX model) and candle (`candle_nn::Linear`), on
//! the CPU, batch 1.
//!
//! Included by the benches with
//! `#[cfg(feature = "peers")] #[path = "peers/mod.rs"] mod peers;`.
//!
//! Threading: tract runs single-threaded unless told otherwise (its default
//! executor is `Executor::SingleThread`). candle's CPU matmul asks
//! `candle_core::utils::get_num_threads()` on every call, which reads the
//! `RAYON_NUM_THREADS` environment variable (default: the number of physical
//! cores) and hands gemm `Parallelism::Rayon(n)` when it is above 1.
//! `CANDLE_NUM_THREADS` does not reach the matmul (it only sizes candle's
//! barrier pool, used by quantized kernels and element-wise ops of 64 Ki
//! elements or more). To measure candle on one thread, call
//! [`candle_single_thread`] at the start of `main` (or run the bench with
//! `RAYON_NUM_THREADS=1`).
#![allow(dead_code)]

use std::cell::RefCell;

use scoop_toss::mlp::DenseMlp;

use tract_onnx::pb;
use tract_onnx::prelude::tract_data::internal::ensure;
use tract_onnx::prelude::*;

/// Error type of the peers' constructors (tract's is `anyhow::Error`).
pub type PeerError = tract_onnx::prelude::TractError;

/// Makes candle's CPU matmul single-threaded (`RAYON_NUM_THREADS=1`) unless
/// the variable is already set, so the caller can still ask for more threads
/// from the command line. Returns the thread count candle will use.
///
/// # Safety
///
/// Writes the process environment: call it before any other thread exists
/// (first thing in `main`), as for [`std::env::set_var`].
pub unsafe fn candle_single_thread() -> usize {
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        // SAFETY: the caller guarantees no other thread runs yet.
        unsafe { std::env::set_var("RAYON_NUM_THREADS", "1") };
    }
    candle_core::utils::get_num_threads()
}

/// tract: the network built as an in-memory ONNX model (one `Gemm` with
/// `transB=1` per layer, `Elu` between them, weights as initializers),
/// parsed by tract_onnx, optimised and made runnable for input shape
/// `[1, in_dim]`.
///
/// The ONNX `ModelProto` is built with `tract_onnx::pb` and handed to
/// `Framework::model_for_proto_model`, which is what `model_for_read` does
/// after decoding bytes; encoding it to bytes first would need a direct
/// `prost` dependency (tract does not re-export `prost::Message`).
pub struct TractMlp {
    state: RefCell<TypedSimpleState>,
    /// Input tensor, reused across calls while tract holds no reference to
    /// it (it drops its values at the end of each run).
    input: RefCell<Arc<Tensor>>,
    in_dim: usize,
    out_dim: usize,
}

fn f32_tensor_proto(name: &str, dims: &[usize], data: &[f32]) -> pb::TensorProto {
    pb::TensorProto {
        name: name.to_string(),
        dims: dims.iter().map(|&d| d as i64).collect(),
        data_type: pb::tensor_proto::DataType::Float as i32,
        float_data: data.to_vec(),
        ..Default::default()
    }
}

fn f32_value_info(name: &str, dims: &[usize]) -> pb::ValueInfoProto {
    use pb::tensor_shape_proto::{Dimension, dimension::Value};
    let shape = pb::TensorShapeProto {
        dim: dims.iter().map(|&d| Dimension { value: Some(Value::DimValue(d as i64)), ..Default::default() }).collect(),
    };
    pb::ValueInfoProto {
        name: name.to_string(),
        r#type: Some(pb::TypeProto {
            value: Some(pb::type_proto::Value::TensorType(pb::type_proto::Tensor {
                elem_type: pb::tensor_proto::DataType::Float as i32,
                shape: Some(shape),
            })),
            ..Default::default()
        }),
        ..Default::default()
    }
}

fn int_attr(name: &str, i: i64) -> pb::AttributeProto {
    pb::AttributeProto {
        name: name.to_string(),
        r#type: pb::attribute_proto::AttributeType::Int as i32,
        i,
        ..Default::default()
    }
}

fn float_attr(name: &str, f: f32) -> pb::AttributeProto {
    pb::AttributeProto {
        name: name.to_string(),
        r#type: pb::attribute_proto::AttributeType::Float as i32,
        f,
        ..Default::default()
    }
}

/// The ONNX model of `net`: input `x` `[1, in]`, output `y` `[1, out]`,
/// opset 13.
pub fn onnx_model(net: &DenseMlp) -> pb::ModelProto {
    let n = net.layers.len();
    let mut initializer = Vec::with_capacity(2 * n);
    let mut node = Vec::with_capacity(2 * n);
    let mut x = "x".to_string();
    for (k, l) in net.layers.iter().enumerate() {
        let (w, b) = (format!("w{k}"), format!("b{k}"));
        initializer.push(f32_tensor_proto(&w, &[l.out_dim, l.in_dim], &l.weight));
        initializer.push(f32_tensor_proto(&b, &[l.out_dim], &l.bias));
        let last = k + 1 == n;
        let z = if last { "y".to_string() } else { format!("z{k}") };
        node.push(pb::NodeProto {
            name: format!("gemm{k}"),
            op_type: "Gemm".to_string(),
            input: vec![x, w, b],
            output: vec![z.clone()],
            attribute: vec![int_attr("transB", 1)],
            ..Default::default()
        });
        x = z;
        if !last {
            let h = format!("h{k}");
            node.push(pb::NodeProto {
                name: format!("elu{k}"),
                op_type: "Elu".to_string(),
                input: vec![x],
                output: vec![h.clone()],
                attribute: vec![float_attr("alpha", 1.0)],
                ..Default::default()
            });
            x = h;
        }
    }
    pb::ModelProto {
        ir_version: 7,
        opset_import: vec![pb::OperatorSetIdProto { domain: String::new(), version: 13 }],
        producer_name: "scoop-toss peers bench".to_string(),
        graph: Some(pb::GraphProto {
            name: "mlp".to_string(),
            node,
            initializer,
            input: vec![f32_value_info("x", &[1, net.in_dim()])],
            output: vec![f32_value_info("y", &[1, net.out_dim()])],
            ..Default::default()
        }),
        ..Default::default()
    }
}

impl TractMlp {
    /// Builds, optimises and plans the model.
    pub fn new(net: &DenseMlp) -> TractResult<Self> {
        let (in_dim, out_dim) = (net.in_dim(), net.out_dim());
        let plan = tract_onnx::onnx()
            .model_for_proto_model(&onnx_model(net))?
            .with_input_fact(0, f32::fact([1, in_dim]).into())?
            .into_optimized()?
            .into_runnable()?;
        let state = plan.spawn()?;
        let input = Arc::new(Tensor::zero::<f32>(&[1, in_dim])?);
        Ok(Self { state: RefCell::new(state), input: RefCell::new(input), in_dim, out_dim })
    }

    /// One batch-1 forward: `input` is `in_dim` floats, `out` `out_dim`.
    pub fn forward(&self, input: &[f32], out: &mut [f32]) {
        self.try_forward(input, out).expect("tract forward");
    }

    fn try_forward(&self, input: &[f32], out: &mut [f32]) -> TractResult<()> {
        ensure!(input.len() == self.in_dim && out.len() == self.out_dim, "bad input/output length");
        let mut held = self.input.borrow_mut();
        if Arc::get_mut(&mut held).is_none() {
            *held = Arc::new(Tensor::zero::<f32>(&[1, self.in_dim])?);
        }
        let t = Arc::get_mut(&mut held).expect("fresh Arc is unique");
        t.try_as_plain_ram_mut()?.as_slice_mut::<f32>()?.copy_from_slice(input);
        let outputs = self.state.borrow_mut().run(tvec![held.clone().into_tvalue()])?;
        out.copy_from_slice(outputs[0].try_as_plain_ram()?.as_slice::<f32>()?);
        Ok(())
    }
}

/// candle: one `candle_nn::Linear` per layer on the CPU device, `elu(1.0)`
/// between them, batch 1. See the module doc for its threading.
pub struct CandleMlp {
    layers: Vec<candle_nn::Linear>,
    in_dim: usize,
    out_dim: usize,
}

impl CandleMlp {
    /// Copies the weights into candle tensors.
    pub fn new(net: &DenseMlp) -> candle_core::Result<Self> {
        let dev = candle_core::Device::Cpu;
        let layers = net
            .layers
            .iter()
            .map(|l| {
                let w = candle_core::Tensor::from_slice(&l.weight, (l.out_dim, l.in_dim), &dev)?;
                let b = candle_core::Tensor::from_slice(&l.bias, l.out_dim, &dev)?;
                Ok(candle_nn::Linear::new(w, Some(b)))
            })
            .collect::<candle_core::Result<_>>()?;
        Ok(Self { layers, in_dim: net.in_dim(), out_dim: net.out_dim() })
    }

    /// One batch-1 forward: `input` is `in_dim` floats, `out` `out_dim`.
    pub fn forward(&self, input: &[f32], out: &mut [f32]) {
        self.try_forward(input, out).expect("candle forward");
    }

    fn try_forward(&self, input: &[f32], out: &mut [f32]) -> candle_core::Result<()> {
        use candle_core::Module;
        if input.len() != self.in_dim || out.len() != self.out_dim {
            candle_core::bail!("bad input/output length");
        }
        let mut h = candle_core::Tensor::from_slice(input, (1, self.in_dim), &candle_core::Device::Cpu)?;
        let n = self.layers.len();
        for (k, l) in self.layers.iter().enumerate() {
            h = l.forward(&h)?;
            if k + 1 < n {
                h = h.elu(1.0)?;
            }
        }
        let (storage, layout) = h.storage_and_layout();
        let candle_core::Storage::Cpu(cpu) = &*storage else { candle_core::bail!("not a CPU tensor") };
        let Some((lo, hi)) = layout.contiguous_offsets() else { candle_core::bail!("non-contiguous output") };
        out.copy_from_slice(&cpu.as_slice::<f32>()?[lo..hi]);
        Ok(())
    }
}
