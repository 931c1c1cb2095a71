//! ONNX interchange of the actor.
//!
//! **Export** writes opset 13: input `obs` [batch, n₀] (f32, symbolic batch), then per layer a
//! `Gemm` (transB = 1, so W keeps veer's nᵢ × nᵢ₋₁ layout) followed by `Relu`, and `Tanh` after
//! the last; output `action` [batch, 2]. Initializers are `W{i}`/`b{i}` as raw little-endian f32.
//!
//! **Import** reads an actor of the same architecture trained elsewhere: a chain from the graph
//! input through linear layers — `Gemm` (alpha = beta = 1, transA = 0, transB 0 or 1) or
//! `MatMul` + `Add` as PyTorch's exporters write them — with `Relu` between them and `Tanh` at the
//! end; weights from initializers or `Constant` nodes, as `float_data` or `raw_data`. Anything
//! else (another activation, a skip connection, f64 weights) is a clear error.

use super::ActorParams;
use anyhow::{anyhow, bail, ensure, Context, Result};
use prost::Message;
use std::collections::HashMap;
use tract_onnx::pb;
use tract_onnx::pb::tensor_proto::DataType;

/// Opset written by [`export`].
pub const OPSET: i64 = 13;
/// ONNX IR version written by [`export`] (IR 7 goes with opset 13).
pub const IR_VERSION: i64 = 7;

fn tensor(name: &str, dims: &[i64], data: &[f32]) -> pb::TensorProto {
    pb::TensorProto {
        name: name.into(),
        dims: dims.to_vec(),
        data_type: DataType::Float as i32,
        raw_data: data.iter().flat_map(|v| v.to_le_bytes()).collect(),
        ..Default::default()
    }
}

fn value_info(name: &str, width: i64) -> pb::ValueInfoProto {
    use pb::tensor_shape_proto::{dimension::Value, Dimension};
    let dim = |v: Value| Dimension {
        value: Some(v),
        ..Default::default()
    };
    pb::ValueInfoProto {
        name: name.into(),
        r#type: Some(pb::TypeProto {
            value: Some(pb::type_proto::Value::TensorType(pb::type_proto::Tensor {
                elem_type: DataType::Float as i32,
                shape: Some(pb::TensorShapeProto {
                    dim: vec![
                        dim(Value::DimParam("batch".into())),
                        dim(Value::DimValue(width)),
                    ],
                }),
            })),
            ..Default::default()
        }),
        ..Default::default()
    }
}

fn node(op: &str, inputs: &[&str], output: &str, attrs: Vec<pb::AttributeProto>) -> pb::NodeProto {
    pb::NodeProto {
        op_type: op.into(),
        name: output.into(),
        input: inputs.iter().map(|s| s.to_string()).collect(),
        output: vec![output.into()],
        attribute: attrs,
        ..Default::default()
    }
}

fn int_attr(name: &str, v: i64) -> pb::AttributeProto {
    pb::AttributeProto {
        name: name.into(),
        r#type: pb::attribute_proto::AttributeType::Int as i32,
        i: v,
        ..Default::default()
    }
}

/// The actor as an ONNX model (bytes of a `ModelProto`).
pub fn export(actor: &ActorParams) -> Result<Vec<u8>> {
    actor.validate()?;
    let layers = actor.widths.len() - 1;
    let mut graph = pb::GraphProto {
        name: format!("veer-actor-{}", actor.model),
        input: vec![value_info("obs", i64::from(actor.widths[0]))],
        output: vec![value_info("action", 2)],
        ..Default::default()
    };
    let mut x = "obs".to_string();
    for l in 0..layers {
        let (w, b) = actor.layer(l);
        let (n_in, n_out) = (i64::from(actor.widths[l]), i64::from(actor.widths[l + 1]));
        let (wn, bn) = (format!("W{}", l + 1), format!("b{}", l + 1));
        graph.initializer.push(tensor(&wn, &[n_out, n_in], w));
        graph.initializer.push(tensor(&bn, &[n_out], b));
        let z = format!("z{}", l + 1);
        graph.node.push(node(
            "Gemm",
            &[&x, &wn, &bn],
            &z,
            vec![int_attr("transB", 1)],
        ));
        let (op, y) = if l + 1 == layers {
            ("Tanh", "action".to_string())
        } else {
            ("Relu", format!("h{}", l + 1))
        };
        graph.node.push(node(op, &[&z], &y, vec![]));
        x = y;
    }
    let model = pb::ModelProto {
        ir_version: IR_VERSION,
        opset_import: vec![pb::OperatorSetIdProto {
            domain: String::new(),
            version: OPSET,
        }],
        producer_name: "veer-train".into(),
        producer_version: env!("CARGO_PKG_VERSION").into(),
        doc_string: format!(
            "veer actor for {}: widths {:?}, ReLU hidden, tanh output",
            actor.model, actor.widths
        ),
        graph: Some(graph),
        ..Default::default()
    };
    Ok(model.encode_to_vec())
}

/// A tensor's f32 values and dims, from `float_data` or `raw_data`.
fn floats(t: &pb::TensorProto) -> Result<(Vec<i64>, Vec<f32>)> {
    ensure!(
        t.data_type == DataType::Float as i32,
        "tensor {:?} is not f32 (ONNX data type {})",
        t.name,
        t.data_type
    );
    let data = if !t.float_data.is_empty() {
        t.float_data.clone()
    } else {
        ensure!(
            t.raw_data.len().is_multiple_of(4),
            "tensor {:?}: raw data not a whole number of f32",
            t.name
        );
        t.raw_data
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect()
    };
    let n: i64 = t.dims.iter().product();
    ensure!(
        n as usize == data.len(),
        "tensor {:?}: dims {:?} but {} values",
        t.name,
        t.dims,
        data.len()
    );
    Ok((t.dims.clone(), data))
}

fn attr_i(n: &pb::NodeProto, name: &str, default: i64) -> i64 {
    n.attribute
        .iter()
        .find(|a| a.name == name)
        .map_or(default, |a| a.i)
}

fn attr_f(n: &pb::NodeProto, name: &str, default: f32) -> f32 {
    n.attribute
        .iter()
        .find(|a| a.name == name)
        .map_or(default, |a| a.f)
}

/// Reads an ONNX actor (see the module docs) into veer's parameter layout.
pub fn import(bytes: &[u8], model: &str) -> Result<ActorParams> {
    let proto =
        pb::ModelProto::decode(bytes).context("not an ONNX model (protobuf decode failed)")?;
    let graph = proto.graph.as_ref().context("ONNX model has no graph")?;
    let mut consts: HashMap<&str, &pb::TensorProto> = graph
        .initializer
        .iter()
        .map(|t| (t.name.as_str(), t))
        .collect();
    for n in &graph.node {
        if n.op_type == "Constant" {
            if let (Some(out), Some(t)) = (
                n.output.first(),
                n.attribute
                    .iter()
                    .find(|a| a.name == "value")
                    .and_then(|a| a.t.as_ref()),
            ) {
                consts.insert(out.as_str(), t);
            }
        }
    }
    let input = graph
        .input
        .iter()
        .find(|i| !consts.contains_key(i.name.as_str()))
        .context("ONNX graph has no data input")?;
    // The one node that consumes `x`, ignoring Constant nodes.
    let consumer = |x: &str| -> Result<&pb::NodeProto> {
        let mut it = graph
            .node
            .iter()
            .filter(|n| n.op_type != "Constant" && n.input.iter().any(|i| i == x));
        let first = it
            .next()
            .ok_or_else(|| anyhow!("nothing consumes {x:?}: the graph ends before the tanh"))?;
        ensure!(
            it.next().is_none(),
            "{x:?} feeds several nodes: not a plain MLP chain"
        );
        Ok(first)
    };
    let weight = |name: &str| -> Result<(Vec<i64>, Vec<f32>)> {
        floats(consts.get(name).ok_or_else(|| {
            anyhow!("{name:?} is not a constant: only fixed weights can be imported")
        })?)
    };
    let data_in = |n: &pb::NodeProto, x: &str| -> Result<()> {
        ensure!(
            n.input.first().map(String::as_str) == Some(x),
            "{} node {:?} does not take the data as its first input",
            n.op_type,
            n.name
        );
        Ok(())
    };

    let mut widths: Vec<u16> = Vec::new();
    let mut params = Vec::new();
    let mut x = input.name.clone();
    loop {
        let n = consumer(&x)?;
        data_in(n, &x)?;
        // One linear layer: W as [out, in] (row-major) and b.
        let (w_oi, n_in, n_out, b, out) = match n.op_type.as_str() {
            "Gemm" => {
                ensure!(attr_f(n, "alpha", 1.0) == 1.0 && attr_f(n, "beta", 1.0) == 1.0, "Gemm {:?} with alpha/beta ≠ 1", n.name);
                ensure!(attr_i(n, "transA", 0) == 0, "Gemm {:?} with transA", n.name);
                let (dims, w) = weight(n.input.get(1).context("Gemm without B")?)?;
                ensure!(dims.len() == 2, "Gemm {:?}: B is not a matrix", n.name);
                let trans_b = attr_i(n, "transB", 0) == 1;
                let (n_out, n_in) = if trans_b { (dims[0], dims[1]) } else { (dims[1], dims[0]) };
                let w_oi = if trans_b { w } else { transpose(&w, n_in as usize, n_out as usize) };
                let b = match n.input.get(2) {
                    Some(c) if !c.is_empty() => weight(c)?.1,
                    _ => vec![0.0; n_out as usize],
                };
                (w_oi, n_in, n_out, b, n.output[0].clone())
            }
            "MatMul" => {
                let (dims, w) = weight(n.input.get(1).context("MatMul without weight")?)?;
                ensure!(dims.len() == 2, "MatMul {:?}: weight is not a matrix", n.name);
                let (n_in, n_out) = (dims[0], dims[1]);
                let add = consumer(&n.output[0])?;
                ensure!(add.op_type == "Add", "MatMul {:?} is not followed by the bias Add", n.name);
                let bias = add.input.iter().find(|i| **i != n.output[0]).context("Add without bias")?;
                (transpose(&w, n_in as usize, n_out as usize), n_in, n_out, weight(bias)?.1, add.output[0].clone())
            }
            other => bail!("unsupported node {other:?} ({:?}) where a linear layer (Gemm or MatMul+Add) was expected", n.name),
        };
        ensure!(
            b.len() as i64 == n_out,
            "bias of layer {} has {} values for {n_out} outputs",
            widths.len(),
            b.len()
        );
        if let Some(&prev) = widths.last() {
            ensure!(
                i64::from(prev) == n_in,
                "layer {} takes {n_in} inputs after a layer of {prev}",
                widths.len()
            );
        } else {
            widths.push(u16::try_from(n_in).context("input too wide")?);
        }
        widths.push(u16::try_from(n_out).context("layer too wide")?);
        params.extend_from_slice(&w_oi);
        params.extend_from_slice(&b);
        let act = consumer(&out)?;
        data_in(act, &out)?;
        match act.op_type.as_str() {
            "Relu" => x = act.output[0].clone(),
            "Tanh" => {
                ensure!(
                    graph.output.iter().any(|o| o.name == act.output[0]),
                    "the tanh output {:?} is not the graph's output",
                    act.output[0]
                );
                break;
            }
            other => bail!("unsupported activation {other:?}: veer actors use ReLU between layers and tanh at the end"),
        }
    }
    let actor = ActorParams {
        model: model.to_string(),
        widths,
        params,
    };
    actor.validate()?;
    Ok(actor)
}

fn transpose(w: &[f32], rows: usize, cols: usize) -> Vec<f32> {
    let mut t = vec![0.0; w.len()];
    for r in 0..rows {
        for c in 0..cols {
            t[c * rows + r] = w[r * cols + c];
        }
    }
    t
}

/// An ONNX actor loaded and optimised by tract for a fixed batch size: the cross-check and the
/// benchmark baseline of veer-core's inference.
pub struct TractActor {
    plan: std::sync::Arc<tract_onnx::prelude::TypedSimplePlan>,
    n_in: usize,
    batch: usize,
}

impl TractActor {
    /// Loads `bytes` for batches of `batch` observations of `n_in` values.
    pub fn new(bytes: &[u8], n_in: usize, batch: usize) -> Result<Self> {
        use tract_onnx::prelude::*;
        ensure!(n_in > 0 && batch > 0, "empty input shape");
        let plan = tract_onnx::onnx()
            .model_for_read(&mut &bytes[..])?
            .with_input_fact(0, f32::fact([batch, n_in]).into())?
            .into_optimized()?
            .into_runnable()?;
        Ok(TractActor { plan, n_in, batch })
    }

    /// The outputs for `obs` (row-major, `batch × n_in` values).
    pub fn run(&self, obs: &[f32]) -> Result<Vec<f32>> {
        use tract_onnx::prelude::*;
        ensure!(
            obs.len() == self.batch * self.n_in,
            "{} values given, the plan takes {} × {}",
            obs.len(),
            self.batch,
            self.n_in
        );
        let input: Tensor =
            tract_ndarray::Array2::from_shape_vec((self.batch, self.n_in), obs.to_vec())?.into();
        let out = self.plan.run(tvec!(input.into()))?;
        let view = out[0].to_plain_array_view::<f32>()?;
        Ok(view.iter().copied().collect())
    }
}

/// Runs an ONNX actor with tract on a batch of observations (row-major, `n₀` values each).
pub fn run_tract(bytes: &[u8], n_in: usize, obs: &[f32]) -> Result<Vec<f32>> {
    ensure!(
        n_in > 0 && obs.len().is_multiple_of(n_in),
        "observations are not a whole number of rows of {n_in}"
    );
    TractActor::new(bytes, n_in, obs.len() / n_in)?.run(obs)
}
