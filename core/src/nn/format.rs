//! The `.hrcnn` model format and its parser: bytes in, a checked [`Model`] or an [`NnError`]
//! out. `scripts/convert_model.py` is the only writer (it converts a TFLite flatbuffer).
//!
//! All integers are little-endian. A file is:
//!
//! | field | type | meaning |
//! |---|---|---|
//! | magic | 6 bytes | `HRCNN\0` |
//! | version | u16 | [`VERSION`] (1) |
//! | tensor count *T* | u32 | activation tensors (batch 1, NHWC) |
//! | shapes | *T* × 3 × u32 | `[h, w, c]` of each; a vector of *n* is `[1, 1, n]`; no zero |
//! | input | u32 | index of the net's input tensor |
//! | layer count *L* | u32 | |
//! | layers | *L* × layer | in execution order |
//! | output count *O* | u32 | |
//! | outputs | *O* × (u16 *len*, *len* bytes UTF-8 name, u32 tensor) | named results |
//!
//! Nothing may follow the outputs. A layer is:
//!
//! | field | type | meaning |
//! |---|---|---|
//! | op | u8 | 1 conv 2-D, 2 depthwise conv 2-D, 3 add, 4 max pool 2-D, 5 mean over h and w, 6 fully connected, 7 logistic |
//! | activation | u8 | fused after the op: 0 none, 1 ReLU, 2 ReLU6 |
//! | input count *n* | u8 | 2 for add, 1 otherwise |
//! | inputs | *n* × u32 | tensor indices, each the net input or an earlier layer's output |
//! | output | u32 | tensor index, written by no other layer |
//! | geometry | 8 × u16 | ops 1, 2, 4 only: kernel h, kernel w, stride h, stride w, pad top, pad bottom, pad left, pad right (TFLite's SAME padding precomputed; each pad < its kernel side) |
//! | weights | blob | ops 1, 2, 6 only |
//! | bias | blob | ops 1, 2, 6 only: one per output channel |
//!
//! A blob is a dtype u8 (1 = IEEE float16, 2 = float32), a count u32 and that many values.
//! Weights keep TFLite's layouts: conv `[oc][kh][kw][ic]`, depthwise `[kh][kw][c]` (depth
//! multiplier 1), fully connected `[out][in]`. Float16 values convert exactly to f32 at load;
//! weights and biases must be finite.
//!
//! Each output shape must follow from its inputs: convolutions and pooling give
//! `[(h + pt + pb − kh) / sh + 1, (w + pl + pr − kw) / sw + 1, c]`, where `c` is the input's
//! for depthwise and pooling, and for conv the output tensor's own (its weights must then hold
//! `c·kh·kw·ic` values); add needs two equal shapes; mean gives `[1, 1, c]`; fully connected
//! flattens its input (`out·in` weights).
//!
//! Semantics: a conv sums over all `kh·kw·ic` taps with padded cells read as 0; depthwise and
//! max pool use only the taps inside the input (padding never wins a max). Each sum starts
//! from the bias and adds the taps in weight order, so results are reproducible bit for bit.
//! The sum of all tensor sizes is capped at [`MAX_TENSOR_ELEMENTS`], which bounds the
//! workspace; weights are bounded by the file length.

use alloc::string::String;
use alloc::vec;
use alloc::vec::Vec;

use super::ops::{self, Activation, Geometry, Shape};
use super::{Layer, Model, Op};

/// The file magic.
pub const MAGIC: [u8; 6] = *b"HRCNN\0";
/// The format version this parser reads.
pub const VERSION: u16 = 1;
/// Cap on the sum of all tensor sizes in f32s (64 MiB of activations).
pub const MAX_TENSOR_ELEMENTS: u64 = 16 << 20;

/// Why model bytes were rejected, or a run could not start.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum NnError {
    /// The file ends inside a field.
    #[error("model truncated at byte {offset}: {needed} more bytes needed, {available} left")]
    Truncated {
        /// Where the field starts.
        offset: usize,
        /// Its size.
        needed: usize,
        /// Bytes left from `offset`.
        available: usize,
    },
    /// Not a `.hrcnn` file.
    #[error("bad magic {actual:?}, expected \"HRCNN\\0\"; run scripts/fetch-model.sh")]
    BadMagic {
        /// The first six bytes.
        actual: [u8; 6],
    },
    /// A format version this build does not read.
    #[error("model format version {actual}, expected {expected}; re-run scripts/fetch-model.sh")]
    Version {
        /// Version in the file.
        actual: u16,
        /// Version supported.
        expected: u16,
    },
    /// [`super::Model::set_kernels`] asked for an instruction set this CPU does not run.
    #[error("the {name} kernels do not run on this CPU")]
    KernelsUnavailable {
        /// The set asked for.
        name: &'static str,
    },
    /// A tensor with a zero dimension.
    #[error("tensor {tensor} has a zero dimension")]
    ZeroDimension {
        /// Tensor index.
        tensor: usize,
    },
    /// Tensors larger in total than [`MAX_TENSOR_ELEMENTS`].
    #[error("tensors hold {elements} values in total, more than the limit {max}")]
    TooLarge {
        /// Total so far (saturating).
        elements: u64,
        /// The limit.
        max: u64,
    },
    /// A tensor index beyond the tensor table.
    #[error("tensor index {index} out of range (model has {count} tensors)")]
    TensorIndex {
        /// Index given.
        index: u32,
        /// Number of tensors.
        count: usize,
    },
    /// An op code outside 1..=7.
    #[error("layer {layer}: unknown op code {code}")]
    UnknownOp {
        /// Layer index.
        layer: usize,
        /// Code found.
        code: u8,
    },
    /// An activation code outside 0..=2.
    #[error("layer {layer}: unknown activation code {code}")]
    UnknownActivation {
        /// Layer index.
        layer: usize,
        /// Code found.
        code: u8,
    },
    /// A blob dtype other than 1 (f16) or 2 (f32).
    #[error("layer {layer}: unknown weight dtype {code}")]
    UnknownDtype {
        /// Layer index.
        layer: usize,
        /// Code found.
        code: u8,
    },
    /// Wrong number of inputs for the op.
    #[error("layer {layer}: {actual} inputs, the op takes {expected}")]
    InputCount {
        /// Layer index.
        layer: usize,
        /// Inputs given.
        actual: u8,
        /// Inputs the op takes.
        expected: u8,
    },
    /// A layer reads a tensor no earlier layer wrote.
    #[error("layer {layer} reads tensor {tensor} before any layer writes it")]
    NotYetComputed {
        /// Layer index.
        layer: usize,
        /// Tensor index.
        tensor: usize,
    },
    /// A layer writes the input or a tensor an earlier layer wrote.
    #[error("layer {layer} writes tensor {tensor}, which already has a value")]
    AlreadyComputed {
        /// Layer index.
        layer: usize,
        /// Tensor index.
        tensor: usize,
    },
    /// A tensor shape that does not follow from the layer's inputs and parameters.
    #[error("layer {layer}: tensor {tensor} is {actual:?}, expected {expected:?}")]
    Shape {
        /// Layer index.
        layer: usize,
        /// Tensor index.
        tensor: usize,
        /// Shape in the file.
        actual: [usize; 3],
        /// Shape the layer implies.
        expected: [usize; 3],
    },
    /// Zero kernel or stride, a pad not smaller than its kernel, or a kernel wider than the
    /// padded input.
    #[error("layer {layer}: bad geometry {actual:?} (kh kw sh sw pt pb pl pr)")]
    Geometry {
        /// Layer index.
        layer: usize,
        /// The eight geometry fields.
        actual: [u16; 8],
    },
    /// A weight or bias blob of the wrong length.
    #[error("layer {layer}: {actual} parameters, expected {expected}")]
    ParamCount {
        /// Layer index.
        layer: usize,
        /// Count in the file.
        actual: u32,
        /// Count the shapes imply.
        expected: usize,
    },
    /// A weight or bias that is infinite or NaN.
    #[error("layer {layer}: a weight or bias is not finite")]
    NonFinite {
        /// Layer index.
        layer: usize,
    },
    /// An output name that is not UTF-8 or repeats an earlier one.
    #[error("output {output}: name is not UTF-8 or is used twice")]
    OutputName {
        /// Output index.
        output: usize,
    },
    /// An output naming a tensor no layer writes.
    #[error("output {output} names tensor {tensor}, which no layer writes")]
    OutputTensor {
        /// Output index.
        output: usize,
        /// Tensor index.
        tensor: usize,
    },
    /// Bytes after the outputs.
    #[error("{count} unexpected bytes after the outputs")]
    TrailingBytes {
        /// How many.
        count: usize,
    },
    /// [`Model::run`] got an input of the wrong length.
    #[error("input has {actual} values, the model takes {expected}")]
    InputLength {
        /// Length given.
        actual: usize,
        /// `h·w·c` of the input shape.
        expected: usize,
    },
    /// [`Model::run`] got a [`Workspace`](super::Workspace) made for another model.
    #[error("workspace was made for a different model")]
    WorkspaceMismatch,
}

/// A cursor over the file bytes; every read is bounds-checked.
struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], NnError> {
        let available = self.bytes.len() - self.pos.min(self.bytes.len());
        let err = NnError::Truncated {
            offset: self.pos,
            needed: n,
            available,
        };
        let end = self.pos.checked_add(n).ok_or(err.clone())?;
        let s = self.bytes.get(self.pos..end).ok_or(err)?;
        self.pos = end;
        Ok(s)
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], NnError> {
        let mut a = [0u8; N];
        a.copy_from_slice(self.take(N)?);
        Ok(a)
    }

    fn u8(&mut self) -> Result<u8, NnError> {
        Ok(self.array::<1>()?[0])
    }

    fn u16(&mut self) -> Result<u16, NnError> {
        Ok(u16::from_le_bytes(self.array()?))
    }

    fn u32(&mut self) -> Result<u32, NnError> {
        Ok(u32::from_le_bytes(self.array()?))
    }

    fn remaining(&self) -> usize {
        self.bytes.len().saturating_sub(self.pos)
    }
}

/// IEEE binary16 → f32, exactly (every f16 value is an f32 value).
pub(crate) fn f16_to_f32(h: u16) -> f32 {
    let sign = u32::from(h >> 15) << 31;
    let exp = u32::from((h >> 10) & 0x1f);
    let man = u32::from(h & 0x3ff);
    if exp == 0 {
        // Zero or subnormal: man · 2^-24, exact in f32.
        let v = man as f32 * (1.0 / 16_777_216.0);
        f32::from_bits(v.to_bits() | sign)
    } else if exp == 0x1f {
        f32::from_bits(sign | 0x7f80_0000 | (man << 13))
    } else {
        f32::from_bits(sign | ((exp + 112) << 23) | (man << 13))
    }
}

/// Reads a blob that must hold `expected` values, as f32.
fn blob(r: &mut Reader<'_>, layer: usize, expected: usize) -> Result<Vec<f32>, NnError> {
    let dtype = r.u8()?;
    let count = r.u32()?;
    if usize::try_from(count).ok() != Some(expected) {
        return Err(NnError::ParamCount {
            layer,
            actual: count,
            expected,
        });
    }
    let values: Vec<f32> = match dtype {
        1 => r
            .take(expected.saturating_mul(2))?
            .chunks_exact(2)
            .map(|b| f16_to_f32(u16::from_le_bytes([b[0], b[1]])))
            .collect(),
        2 => r
            .take(expected.saturating_mul(4))?
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect(),
        code => return Err(NnError::UnknownDtype { layer, code }),
    };
    if values.iter().any(|v| !v.is_finite()) {
        return Err(NnError::NonFinite { layer });
    }
    Ok(values)
}

fn geometry(
    r: &mut Reader<'_>,
    layer: usize,
    input: Shape,
) -> Result<(Geometry, [usize; 2]), NnError> {
    let mut f = [0u16; 8];
    for v in &mut f {
        *v = r.u16()?;
    }
    let g = Geometry {
        kh: usize::from(f[0]),
        kw: usize::from(f[1]),
        sh: usize::from(f[2]),
        sw: usize::from(f[3]),
        pt: usize::from(f[4]),
        pb: usize::from(f[5]),
        pl: usize::from(f[6]),
        pr: usize::from(f[7]),
    };
    let bad = NnError::Geometry { layer, actual: f };
    // Pads smaller than the kernel guarantee every output window overlaps the input.
    if g.kh == 0 || g.kw == 0 || g.sh == 0 || g.sw == 0 || g.pt >= g.kh || g.pb >= g.kh {
        return Err(bad);
    }
    if g.pl >= g.kw || g.pr >= g.kw {
        return Err(bad);
    }
    let ph = input.h + g.pt + g.pb;
    let pw = input.w + g.pl + g.pr;
    if ph < g.kh || pw < g.kw {
        return Err(bad);
    }
    Ok((g, [(ph - g.kh) / g.sh + 1, (pw - g.kw) / g.sw + 1]))
}

/// Parses and checks a whole model; see the module docs for the layout.
pub(crate) fn parse(bytes: &[u8]) -> Result<Model, NnError> {
    let mut r = Reader { bytes, pos: 0 };
    let magic: [u8; 6] = r.array()?;
    if magic != MAGIC {
        return Err(NnError::BadMagic { actual: magic });
    }
    let version = r.u16()?;
    if version != VERSION {
        return Err(NnError::Version {
            actual: version,
            expected: VERSION,
        });
    }

    let n_tensors = r.u32()?;
    // Taking the whole table first bounds the allocation by the file length.
    let table = r.take((n_tensors as usize).saturating_mul(12))?;
    let mut shapes = Vec::with_capacity(table.len() / 12);
    let mut total: u64 = 0;
    for (t, rec) in table.chunks_exact(12).enumerate() {
        let d = |i: usize| u32::from_le_bytes([rec[i], rec[i + 1], rec[i + 2], rec[i + 3]]);
        let (h, w, c) = (d(0), d(4), d(8));
        if h == 0 || w == 0 || c == 0 {
            return Err(NnError::ZeroDimension { tensor: t });
        }
        let n = u64::from(h)
            .saturating_mul(u64::from(w))
            .saturating_mul(u64::from(c));
        total = total.saturating_add(n);
        if total > MAX_TENSOR_ELEMENTS {
            return Err(NnError::TooLarge {
                elements: total,
                max: MAX_TENSOR_ELEMENTS,
            });
        }
        // Each dimension is ≤ the total, so it fits a usize on every target.
        shapes.push(Shape {
            h: h as usize,
            w: w as usize,
            c: c as usize,
        });
    }
    let count = shapes.len();
    let index = |i: u32| -> Result<usize, NnError> {
        let u = i as usize;
        if u < count && u64::from(i) < u64::from(n_tensors) {
            Ok(u)
        } else {
            Err(NnError::TensorIndex { index: i, count })
        }
    };
    let input = index(r.u32()?)?;
    let mut computed = vec![false; count];
    computed[input] = true;

    let n_layers = r.u32()?;
    let mut layers = Vec::new();
    let mut macs: u64 = 0;
    let mut scratch_len = 0usize;
    for li in 0..n_layers as usize {
        let code = r.u8()?;
        let act = match r.u8()? {
            0 => Activation::None,
            1 => Activation::Relu,
            2 => Activation::Relu6,
            code => return Err(NnError::UnknownActivation { layer: li, code }),
        };
        if !(1..=7).contains(&code) {
            return Err(NnError::UnknownOp { layer: li, code });
        }
        let n_in = r.u8()?;
        let want_in = if code == 3 { 2 } else { 1 };
        if n_in != want_in {
            return Err(NnError::InputCount {
                layer: li,
                actual: n_in,
                expected: want_in,
            });
        }
        let mut inputs = [0usize; 2];
        for slot in inputs.iter_mut().take(usize::from(n_in)) {
            let t = index(r.u32()?)?;
            if !computed[t] {
                return Err(NnError::NotYetComputed {
                    layer: li,
                    tensor: t,
                });
            }
            *slot = t;
        }
        if n_in == 1 {
            inputs[1] = inputs[0];
        }
        let output = index(r.u32()?)?;
        if computed[output] {
            return Err(NnError::AlreadyComputed {
                layer: li,
                tensor: output,
            });
        }
        let x = shapes[inputs[0]];
        let y = shapes[output];
        let check = |expected: [usize; 3]| -> Result<(), NnError> {
            if [y.h, y.w, y.c] == expected {
                Ok(())
            } else {
                Err(NnError::Shape {
                    layer: li,
                    tensor: output,
                    actual: [y.h, y.w, y.c],
                    expected,
                })
            }
        };
        let out_px = (y.h as u64) * (y.w as u64);
        let op = match code {
            1 | 2 => {
                let (geom, [oh, ow]) = geometry(&mut r, li, x)?;
                let depthwise = code == 2;
                check([oh, ow, if depthwise { x.c } else { y.c }])?;
                let taps = geom.kh * geom.kw; // ≤ 2^32 even on wasm32
                let per_px = if depthwise {
                    taps.saturating_mul(x.c)
                } else {
                    taps.saturating_mul(x.c).saturating_mul(y.c)
                };
                let weights = blob(&mut r, li, per_px)?;
                let bias = blob(&mut r, li, y.c)?;
                macs = macs.saturating_add(out_px.saturating_mul(per_px as u64));
                if depthwise {
                    Op::Depthwise {
                        geom,
                        weights,
                        bias,
                    }
                } else if geom.is_pointwise() {
                    // The whole input, transposed into tiles (the last one padded).
                    let tiled = (x.h * x.w).div_ceil(ops::PX_MAX) * ops::PX_MAX;
                    scratch_len = scratch_len.max(tiled.saturating_mul(x.c));
                    Op::Pointwise {
                        weights: ops::pack_weights(&weights, y.c, x.c),
                        bias,
                    }
                } else {
                    // The weight blob was read, so taps·ic ≤ the file length: no overflow.
                    let k = taps * x.c;
                    scratch_len = scratch_len.max(ops::PX_MAX * k);
                    Op::Conv {
                        weights: ops::pack_weights(&weights, y.c, k),
                        geom,
                        bias,
                    }
                }
            }
            3 => {
                let b = shapes[inputs[1]];
                if b != x {
                    return Err(NnError::Shape {
                        layer: li,
                        tensor: inputs[1],
                        actual: [b.h, b.w, b.c],
                        expected: [x.h, x.w, x.c],
                    });
                }
                check([x.h, x.w, x.c])?;
                Op::Add
            }
            4 => {
                let (geom, [oh, ow]) = geometry(&mut r, li, x)?;
                check([oh, ow, x.c])?;
                let per_px = (geom.kh * geom.kw).saturating_mul(x.c) as u64;
                macs = macs.saturating_add(out_px.saturating_mul(per_px));
                Op::MaxPool { geom }
            }
            5 => {
                check([1, 1, x.c])?;
                Op::Mean
            }
            6 => {
                let (n_in, n_out) = (x.len(), y.len());
                let weights = blob(&mut r, li, n_in.saturating_mul(n_out))?;
                let bias = blob(&mut r, li, n_out)?;
                macs = macs.saturating_add((n_in as u64).saturating_mul(n_out as u64));
                Op::FullyConnected { weights, bias }
            }
            _ => {
                check([x.h, x.w, x.c])?;
                Op::Logistic
            }
        };
        computed[output] = true;
        layers.push(Layer {
            op,
            act,
            inputs,
            output,
        });
    }

    let n_out = r.u32()?;
    let mut outputs: Vec<(String, usize)> = Vec::new();
    for o in 0..n_out as usize {
        let len = usize::from(r.u16()?);
        let name =
            core::str::from_utf8(r.take(len)?).map_err(|_| NnError::OutputName { output: o })?;
        if outputs.iter().any(|(n, _)| n == name) {
            return Err(NnError::OutputName { output: o });
        }
        let t = index(r.u32()?)?;
        if t == input || !computed[t] {
            return Err(NnError::OutputTensor {
                output: o,
                tensor: t,
            });
        }
        outputs.push((String::from(name), t));
    }
    if r.remaining() != 0 {
        return Err(NnError::TrailingBytes {
            count: r.remaining(),
        });
    }

    let (slot_of, slot_len) = plan(&shapes, input, &layers, &outputs);
    Ok(Model {
        shapes,
        input,
        layers,
        outputs,
        slot_of,
        slot_len,
        scratch_len,
        macs,
        kernels: ops::Kernels::detect(),
    })
}

/// Assigns each computed tensor a workspace buffer, reusing buffers of tensors no later layer
/// reads. A layer's output is placed before its inputs are released, so it never shares a
/// buffer with them; outputs of the net are never released.
fn plan(
    shapes: &[Shape],
    input: usize,
    layers: &[Layer],
    outputs: &[(String, usize)],
) -> (Vec<usize>, Vec<usize>) {
    const KEEP: usize = usize::MAX;
    let mut last_use = vec![None::<usize>; shapes.len()];
    for (li, l) in layers.iter().enumerate() {
        for &t in &l.inputs {
            if let Some(u) = last_use.get_mut(t) {
                *u = Some(li);
            }
        }
    }
    for &(_, t) in outputs {
        if let Some(u) = last_use.get_mut(t) {
            *u = Some(KEEP);
        }
    }
    let mut slot_of = vec![usize::MAX; shapes.len()];
    let mut slot_len: Vec<usize> = Vec::new();
    let mut free: Vec<usize> = Vec::new();
    for (li, l) in layers.iter().enumerate() {
        let need = shapes.get(l.output).map_or(0, Shape::len);
        // Best fit among free buffers, else grow the largest free one, else a new one.
        let len_of = |s: &usize| slot_len.get(*s).copied().unwrap_or(0);
        let fit = free
            .iter()
            .enumerate()
            .filter(|(_, s)| len_of(s) >= need)
            .min_by_key(|(_, s)| len_of(s))
            .or_else(|| free.iter().enumerate().max_by_key(|(_, s)| len_of(s)))
            .map(|(i, _)| i);
        let slot = match fit {
            Some(i) => free.swap_remove(i),
            None => {
                slot_len.push(0);
                slot_len.len() - 1
            }
        };
        if let Some(n) = slot_len.get_mut(slot) {
            *n = (*n).max(need);
        }
        if let Some(s) = slot_of.get_mut(l.output) {
            *s = slot;
        }
        let mut release = |t: usize| {
            if t != input && !matches!(last_use.get(t), Some(Some(u)) if *u != li) {
                if let Some(&s) = slot_of.get(t) {
                    if !free.contains(&s) {
                        free.push(s);
                    }
                }
            }
        };
        release(l.inputs[0]);
        if l.inputs[1] != l.inputs[0] {
            release(l.inputs[1]);
        }
        // An output nobody reads is dead at once.
        if matches!(last_use.get(l.output), Some(None)) {
            release(l.output);
        }
    }
    (slot_of, slot_len)
}
