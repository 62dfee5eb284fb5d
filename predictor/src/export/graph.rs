//! Writing an ONNX graph: the protobuf structs of `tract_onnx::pb`, named values, f32
//! and int64 initializers, nodes with attributes, and the layers the three networks
//! share (linear layers over the safetensors weights).

use crate::infer::Weights;
use crate::model_file::ModelError;
use tract_onnx::pb::attribute_proto::AttributeType;
use tract_onnx::pb::tensor_proto::DataType;
use tract_onnx::pb::tensor_shape_proto::{Dimension, dimension};
use tract_onnx::pb::type_proto::{self, Tensor as TensorType};
use tract_onnx::pb::{
    AttributeProto, GraphProto, ModelProto, NodeProto, OperatorSetIdProto, TensorProto, TensorShapeProto, TypeProto,
    ValueInfoProto,
};

/// The opset of the exported graphs: 17, the first with LayerNormalization.
pub const OPSET: i64 = 17;
/// The IR version of opset 17.
const IR_VERSION: i64 = 8;
/// The exported graph's input, `[batch, inputs]` normalized theta.
pub const INPUT: &str = "theta";
/// The exported graph's output, `[batch, plans * steps * width]`, plan-major.
pub const OUTPUT: &str = "outputs";

/// A graph being written: its nodes and initializers, each value named once.
#[derive(Default)]
pub struct Graph {
    nodes: Vec<NodeProto>,
    initializers: Vec<TensorProto>,
    count: usize,
}

/// An attribute of a node.
pub enum Attr {
    /// An integer.
    Int(&'static str, i64),
    /// A float.
    Float(&'static str, f32),
    /// Integers.
    Ints(&'static str, Vec<i64>),
}

impl Attr {
    fn proto(self) -> AttributeProto {
        let mut a = AttributeProto::default();
        match self {
            Attr::Int(name, i) => (a.name, a.r#type, a.i) = (name.into(), AttributeType::Int as i32, i),
            Attr::Float(name, f) => (a.name, a.r#type, a.f) = (name.into(), AttributeType::Float as i32, f),
            Attr::Ints(name, ints) => (a.name, a.r#type, a.ints) = (name.into(), AttributeType::Ints as i32, ints),
        }
        a
    }
}

fn dims(shape: &[usize]) -> Vec<i64> {
    shape.iter().map(|&d| d as i64).collect()
}

/// A value's type: f32 of `shape`, `None` a symbolic `batch` dimension.
fn value_info(name: &str, shape: &[Option<usize>]) -> ValueInfoProto {
    let dim = shape
        .iter()
        .map(|d| Dimension {
            denotation: String::new(),
            value: Some(match d {
                Some(n) => dimension::Value::DimValue(*n as i64),
                None => dimension::Value::DimParam("batch".into()),
            }),
        })
        .collect();
    let tensor = TensorType { elem_type: DataType::Float as i32, shape: Some(TensorShapeProto { dim }) };
    ValueInfoProto {
        name: name.into(),
        r#type: Some(TypeProto { denotation: String::new(), value: Some(type_proto::Value::TensorType(tensor)) }),
        ..Default::default()
    }
}

impl Graph {
    fn fresh(&mut self, hint: &str) -> String {
        self.count += 1;
        format!("{hint}_{}", self.count)
    }

    /// An f32 initializer `name` of `shape` (row-major `data`); its name.
    pub fn floats(&mut self, name: &str, shape: &[usize], data: Vec<f32>) -> String {
        let raw = data.iter().flat_map(|x| x.to_le_bytes()).collect();
        self.initializers.push(TensorProto {
            name: name.into(),
            dims: dims(shape),
            data_type: DataType::Float as i32,
            raw_data: raw,
            ..Default::default()
        });
        name.into()
    }

    /// An int64 vector initializer (shapes, axes); its name.
    pub fn ints(&mut self, hint: &str, data: &[i64]) -> String {
        let name = self.fresh(hint);
        self.initializers.push(TensorProto {
            name: name.clone(),
            dims: vec![data.len() as i64],
            data_type: DataType::Int64 as i32,
            raw_data: data.iter().flat_map(|x| x.to_le_bytes()).collect(),
            ..Default::default()
        });
        name
    }

    /// A node `op` of `inputs`; the name of its (one) output.
    pub fn node(&mut self, op: &str, inputs: &[&str], attrs: Vec<Attr>) -> String {
        let out = self.fresh(&op.to_lowercase());
        self.node_into(op, inputs, attrs, &out);
        out
    }

    /// A node `op` of `inputs` whose output is named `out`.
    pub fn node_into(&mut self, op: &str, inputs: &[&str], attrs: Vec<Attr>, out: &str) {
        self.nodes.push(NodeProto {
            input: inputs.iter().map(|s| s.to_string()).collect(),
            output: vec![out.into()],
            name: format!("{op}_{}", self.nodes.len()),
            op_type: op.into(),
            attribute: attrs.into_iter().map(Attr::proto).collect(),
            ..Default::default()
        });
    }

    /// `x W^T + b` over the last axis of a 2-d `x` (Gemm), the layer `name` of `weights`.
    pub fn gemm(
        &mut self,
        w: &Weights,
        name: &str,
        x: &str,
        inputs: usize,
        outputs: usize,
    ) -> Result<String, ModelError> {
        let weight = self.floats(
            &format!("{name}.weight"),
            &[outputs, inputs],
            w.tensor(&format!("{name}.weight"), &[outputs, inputs])?,
        );
        let bias = self.floats(&format!("{name}.bias"), &[outputs], w.tensor(&format!("{name}.bias"), &[outputs])?);
        Ok(self.node("Gemm", &[x, &weight, &bias], vec![Attr::Int("transB", 1)]))
    }

    /// `x W^T + b` over the last axis of an `x` of any rank (MatMul by the transposed
    /// weight, then Add).
    pub fn linear(
        &mut self,
        w: &Weights,
        name: &str,
        x: &str,
        inputs: usize,
        outputs: usize,
    ) -> Result<String, ModelError> {
        let rows = w.tensor(&format!("{name}.weight"), &[outputs, inputs])?;
        let mut transposed = vec![0.0; rows.len()];
        for o in 0..outputs {
            for i in 0..inputs {
                transposed[i * outputs + o] = rows[o * inputs + i];
            }
        }
        let weight = self.floats(&format!("{name}.weight_t"), &[inputs, outputs], transposed);
        let bias = self.floats(&format!("{name}.bias"), &[outputs], w.tensor(&format!("{name}.bias"), &[outputs])?);
        let product = self.node("MatMul", &[x, &weight], vec![]);
        Ok(self.node("Add", &[&product, &bias], vec![]))
    }

    /// The model: input [`INPUT`] `[batch, inputs]`, output [`OUTPUT`] `[batch, outputs]`
    /// (the last node's output must be named [`OUTPUT`]).
    pub fn finish(self, name: &str, inputs: usize, outputs: usize) -> ModelProto {
        let graph = GraphProto {
            node: self.nodes,
            name: name.into(),
            initializer: self.initializers,
            input: vec![value_info(INPUT, &[None, Some(inputs)])],
            output: vec![value_info(OUTPUT, &[None, Some(outputs)])],
            ..Default::default()
        };
        ModelProto {
            ir_version: IR_VERSION,
            opset_import: vec![OperatorSetIdProto { domain: String::new(), version: OPSET }],
            producer_name: "toast-rt".into(),
            producer_version: env!("CARGO_PKG_VERSION").into(),
            graph: Some(graph),
            ..Default::default()
        }
    }
}
