//! A small, deterministic neural-network inference engine: it owns loading a converted model
//! ([`Model::from_bytes`], the `.hrcnn` format of [`format`]), the activation buffers
//! ([`Workspace`]) and one forward pass ([`Model::run`]). It runs MediaPipe's
//! `hand_landmark_lite` hand-landmark net (converted by `scripts/fetch-model.sh`).
//!
//! Determinism: every kernel sums each output in one fixed order (bias first, then the taps and
//! input channels in order), vectorising only *across* independent outputs, and Rust never fuses
//! a multiply and an add; the only transcendental is `libm::expf`. So x86_64 and wasm32 give
//! bit-identical outputs for the same input.
//!
//! ```no_run
//! # fn demo(bytes: &[u8], crop: &[f32]) -> Result<(), hrc_core::nn::NnError> {
//! use hrc_core::nn::{Model, Workspace};
//! let model = Model::from_bytes(bytes)?;
//! let mut ws = Workspace::new(&model);
//! model.run(crop, &mut ws)?; // crop: 224×224×3 RGB in [0, 1], NHWC
//! let landmarks = ws.output(model.output_index("Identity").unwrap_or(usize::MAX));
//! # let _ = landmarks; Ok(()) }
//! ```

pub mod format;
mod ops;
#[cfg(test)]
mod tests;

use alloc::string::String;
use alloc::vec;
use alloc::vec::Vec;

pub use format::{NnError, MAX_TENSOR_ELEMENTS};
pub use ops::Kernels;
use ops::{Activation, Geometry, Shape};

/// One operation of the net, with its weights in the layout its kernel reads.
#[derive(Debug, Clone, PartialEq)]
enum Op {
    /// A 1×1, stride-1, unpadded convolution: weights packed by [`ops::pack_weights`].
    Pointwise { weights: Vec<f32>, bias: Vec<f32> },
    /// A general convolution: weights `[kh][kw][ic]` per output channel, packed by
    /// [`ops::pack_weights`].
    Conv {
        geom: Geometry,
        weights: Vec<f32>,
        bias: Vec<f32>,
    },
    /// Depthwise convolution (depth multiplier 1): weights `[kh][kw][c]`.
    Depthwise {
        geom: Geometry,
        weights: Vec<f32>,
        bias: Vec<f32>,
    },
    /// Elementwise sum of two tensors of one shape.
    Add,
    /// Max pooling; padded cells never win.
    MaxPool { geom: Geometry },
    /// Mean over height and width: `[h, w, c]` → `[1, 1, c]`.
    Mean,
    /// `out[o] = bias[o] + Σ_i in[i]·w[o][i]`: weights `[out][in]`.
    FullyConnected { weights: Vec<f32>, bias: Vec<f32> },
    /// `1 / (1 + e^-x)`.
    Logistic,
}

/// One layer: an op, its fused activation, and the tensors it reads and writes.
#[derive(Debug, Clone, PartialEq)]
struct Layer {
    op: Op,
    act: Activation,
    /// Tensor indices read (`inputs[1]` only for [`Op::Add`]).
    inputs: [usize; 2],
    /// Tensor index written.
    output: usize,
}

/// A loaded net: tensor shapes, layers in execution order with f32 weights, named outputs, and
/// the buffer plan its [`Workspace`] follows. Its `Debug` output is a summary (no weights).
#[derive(Clone, PartialEq)]
pub struct Model {
    shapes: Vec<Shape>,
    input: usize,
    layers: Vec<Layer>,
    outputs: Vec<(String, usize)>,
    /// Workspace buffer each tensor lives in (`usize::MAX` for the input and unused tensors).
    slot_of: Vec<usize>,
    /// Length of each workspace buffer, in f32s.
    slot_len: Vec<usize>,
    /// Length of the scratch buffer the pointwise kernel transposes input tiles into.
    scratch_len: usize,
    macs: u64,
    /// The instruction set the convolutions run with ([`Kernels::detect`] at load).
    kernels: Kernels,
}

impl Model {
    /// Parses a `.hrcnn` model (see [`format`]). Every count, index and shape is checked; bad
    /// bytes give an [`NnError`], never a panic, and allocation stays bounded by
    /// [`MAX_TENSOR_ELEMENTS`] and the length of `bytes`.
    pub fn from_bytes(bytes: &[u8]) -> Result<Model, NnError> {
        format::parse(bytes)
    }

    /// Shape `[h, w, c]` of the input [`Model::run`] expects (NHWC, batch 1):
    /// `[224, 224, 3]` for the hand-landmark net.
    pub fn input_shape(&self) -> [usize; 3] {
        self.shapes
            .get(self.input)
            .map_or([0; 3], |s| [s.h, s.w, s.c])
    }

    /// Index of the output called `name` (e.g. `"Identity"`), for [`Workspace::output`].
    pub fn output_index(&self, name: &str) -> Option<usize> {
        self.outputs.iter().position(|(n, _)| n == name)
    }

    /// Names of the outputs, in index order.
    pub fn output_names(&self) -> impl Iterator<Item = &str> {
        self.outputs.iter().map(|(n, _)| n.as_str())
    }

    /// Multiply-adds of one [`Model::run`] (convolutions and fully connected layers).
    pub fn macs(&self) -> u64 {
        self.macs
    }

    /// The instruction set the convolutions run with: the fastest this CPU has, unless
    /// [`Model::set_kernels`] chose another. Every set gives the same bits.
    pub fn kernels(&self) -> Kernels {
        self.kernels
    }

    /// Runs the convolutions with `kernels` (to compare the sets, or to pin the baseline).
    ///
    /// Errors: [`NnError::KernelsUnavailable`] if this CPU does not run them; the model is
    /// unchanged then.
    pub fn set_kernels(&mut self, kernels: Kernels) -> Result<(), NnError> {
        if !kernels.is_available() {
            return Err(NnError::KernelsUnavailable {
                name: kernels.name(),
            });
        }
        self.kernels = kernels;
        Ok(())
    }

    /// Values (f32) of all workspace buffers a [`Workspace`] for this model holds: at most
    /// [`MAX_TENSOR_ELEMENTS`] plus a scratch buffer the size of the largest convolution
    /// input (a 1×1 convolution transposes its whole input).
    pub fn workspace_len(&self) -> usize {
        self.slot_len.iter().sum::<usize>() + self.scratch_len
    }

    /// Runs the net on an NHWC f32 input of `input_shape()` length; outputs stay in `ws`
    /// (read them with [`Workspace::output`]). Allocates nothing.
    ///
    /// Errors: [`NnError::InputLength`] for a wrong-sized input,
    /// [`NnError::WorkspaceMismatch`] for a workspace made for another model.
    pub fn run(&self, input: &[f32], ws: &mut Workspace) -> Result<(), NnError> {
        let need = self.shapes.get(self.input).map_or(0, Shape::len);
        if input.len() != need {
            return Err(NnError::InputLength {
                actual: input.len(),
                expected: need,
            });
        }
        let fits = ws.slots.len() == self.slot_len.len()
            && ws
                .slots
                .iter()
                .zip(&self.slot_len)
                .all(|(s, &n)| s.len() == n)
            && ws.scratch.len() == self.scratch_len;
        if !fits {
            return Err(NnError::WorkspaceMismatch);
        }
        for layer in &self.layers {
            self.run_layer(layer, input, ws)?;
        }
        Ok(())
    }

    /// The data of tensor `t`: the model input or a prefix of its workspace buffer.
    fn tensor<'a>(&self, t: usize, input: &'a [f32], slots: &'a [Vec<f32>]) -> &'a [f32] {
        if t == self.input {
            return input;
        }
        let len = self.shapes.get(t).map_or(0, Shape::len);
        self.slot_of
            .get(t)
            .and_then(|&s| slots.get(s))
            .and_then(|v| v.get(..len))
            .unwrap_or(&[])
    }

    fn run_layer(&self, layer: &Layer, input: &[f32], ws: &mut Workspace) -> Result<(), NnError> {
        let slot = self
            .slot_of
            .get(layer.output)
            .copied()
            .ok_or(NnError::WorkspaceMismatch)?;
        // The output buffer is moved out while the inputs are borrowed: the buffer plan never
        // puts a layer's output in the same buffer as one of its inputs.
        let mut out_buf =
            core::mem::take(ws.slots.get_mut(slot).ok_or(NnError::WorkspaceMismatch)?);
        let oshape = self.shapes.get(layer.output).copied().unwrap_or_default();
        let ishape = self
            .shapes
            .get(layer.inputs[0])
            .copied()
            .unwrap_or_default();
        let x = self.tensor(layer.inputs[0], input, &ws.slots);
        let y = self.tensor(layer.inputs[1], input, &ws.slots);
        let yshape = self
            .shapes
            .get(layer.inputs[1])
            .copied()
            .unwrap_or_default();
        // The kernels index within these lengths only; the parser made them consistent with
        // the weights, so this check fails only for a workspace of another model.
        let result = match out_buf.get_mut(..oshape.len()) {
            Some(out) if x.len() == ishape.len() && y.len() == yshape.len() => {
                let act = layer.act;
                match &layer.op {
                    Op::Pointwise { weights, bias } => ops::pointwise(
                        self.kernels,
                        x,
                        ishape.c,
                        weights,
                        bias,
                        act,
                        out,
                        &mut ws.scratch,
                    ),
                    Op::Conv {
                        geom,
                        weights,
                        bias,
                    } => ops::conv2d(
                        self.kernels,
                        x,
                        ishape,
                        weights,
                        bias,
                        geom,
                        act,
                        out,
                        oshape,
                        &mut ws.scratch,
                    ),
                    Op::Depthwise {
                        geom,
                        weights,
                        bias,
                    } => ops::depthwise(
                        self.kernels,
                        x,
                        ishape,
                        weights,
                        bias,
                        geom,
                        act,
                        out,
                        oshape,
                    ),
                    Op::Add => ops::add(x, y, act, out),
                    Op::MaxPool { geom } => ops::max_pool(x, ishape, geom, act, out, oshape),
                    Op::Mean => ops::mean(x, ishape, out),
                    Op::FullyConnected { weights, bias } => {
                        ops::fully_connected(x, weights, bias, act, out)
                    }
                    Op::Logistic => ops::logistic(x, out),
                }
                Ok(())
            }
            _ => Err(NnError::WorkspaceMismatch),
        };
        if let Some(s) = ws.slots.get_mut(slot) {
            *s = out_buf;
        }
        result
    }
}

impl core::fmt::Debug for Model {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Model")
            .field("input_shape", &self.input_shape())
            .field("layers", &self.layers.len())
            .field("tensors", &self.shapes.len())
            .field("outputs", &self.outputs)
            .field("macs", &self.macs)
            .field("kernels", &self.kernels)
            .field("workspace_len", &self.workspace_len())
            .finish()
    }
}

/// All activation buffers of one [`Model`], allocated once by [`Workspace::new`] and reused by
/// every [`Model::run`]. Tensors whose lifetimes do not overlap share a buffer. Its `Debug`
/// output gives the buffer sizes, not their contents.
#[derive(Clone, PartialEq)]
pub struct Workspace {
    slots: Vec<Vec<f32>>,
    scratch: Vec<f32>,
    /// Per output: (buffer, length).
    outputs: Vec<(usize, usize)>,
}

impl core::fmt::Debug for Workspace {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let sizes: Vec<usize> = self.slots.iter().map(Vec::len).collect();
        f.debug_struct("Workspace")
            .field("buffers", &sizes)
            .field("scratch", &self.scratch.len())
            .finish()
    }
}

impl Workspace {
    /// Allocates the buffers `model` needs.
    pub fn new(model: &Model) -> Workspace {
        Workspace {
            slots: model.slot_len.iter().map(|&n| vec![0.0; n]).collect(),
            scratch: vec![0.0; model.scratch_len],
            outputs: model
                .outputs
                .iter()
                .map(|&(_, t)| {
                    let slot = model.slot_of.get(t).copied().unwrap_or(usize::MAX);
                    (slot, model.shapes.get(t).map_or(0, Shape::len))
                })
                .collect(),
        }
    }

    /// Output `index` (see [`Model::output_index`]) of the last [`Model::run`]; an empty slice
    /// if `index` is out of range.
    pub fn output(&self, index: usize) -> &[f32] {
        self.outputs
            .get(index)
            .and_then(|&(slot, len)| self.slots.get(slot)?.get(..len))
            .unwrap_or(&[])
    }
}
