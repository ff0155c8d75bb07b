//! Whole-model tests: small nets written in the `.hrcnn` format by a test encoder, run through
//! [`Model::run`] and compared bit for bit with a naive evaluation that keeps every tensor
//! apart (so the buffer sharing is checked too); every parser error; mutated files.

use super::format::{f16_to_f32, MAGIC, VERSION};
use super::ops::tests::{
    bits, naive_conv, naive_depthwise, naive_fc, naive_max_pool, out_size, same, values,
};
use super::ops::{Activation, Geometry, Shape};
use super::*;
use proptest::prelude::*;
use std::string::ToString;
use std::vec::Vec;

/// A layer as the reference evaluator sees it.
#[derive(Debug, Clone)]
enum Spec {
    Conv {
        dw: bool,
        act: u8,
        x: u32,
        y: u32,
        g: [u16; 8],
        w: Vec<f32>,
        b: Vec<f32>,
    },
    Add {
        act: u8,
        a: u32,
        b: u32,
        y: u32,
    },
    Pool {
        act: u8,
        x: u32,
        y: u32,
        g: [u16; 8],
    },
    Mean {
        x: u32,
        y: u32,
    },
    Fc {
        act: u8,
        x: u32,
        y: u32,
        w: Vec<f32>,
        b: Vec<f32>,
    },
    Logistic {
        x: u32,
        y: u32,
    },
}

/// A net under construction: its tensors, layers (encoded and as [`Spec`]) and outputs.
#[derive(Debug, Clone, Default)]
struct Net {
    tensors: Vec<[u32; 3]>,
    input: u32,
    layers: Vec<(Vec<u8>, Spec)>,
    outputs: Vec<(std::string::String, u32)>,
    /// Weights of conv/fc layers are written as f16 when set (values must be f16-exact).
    f16: bool,
}

fn f16_values(seed: u64, n: usize) -> (Vec<f32>, Vec<u16>) {
    // Finite halves of magnitude 2^-5 .. 2^2 with random mantissas and signs.
    let raw = values(seed, n);
    let h: Vec<u16> = raw
        .iter()
        .map(|v| {
            let b = v.to_bits();
            let sign = ((b >> 31) as u16) << 15;
            let exp = 10 + ((b >> 8) % 8) as u16;
            sign | (exp << 10) | (b & 0x3ff) as u16
        })
        .collect();
    (h.iter().map(|&v| f16_to_f32(v)).collect(), h)
}

impl Net {
    fn tensor(&mut self, h: u32, w: u32, c: u32) -> u32 {
        self.tensors.push([h, w, c]);
        (self.tensors.len() - 1) as u32
    }

    fn shape(&self, t: u32) -> Shape {
        let [h, w, c] = self.tensors[t as usize];
        Shape {
            h: h as usize,
            w: w as usize,
            c: c as usize,
        }
    }

    /// Weights for a new layer: f16-exact when the net stores f16, with their blob bytes.
    fn params(&self, seed: u64, n: usize) -> (Vec<f32>, Vec<u8>) {
        let mut blob = Vec::new();
        if self.f16 {
            let (v, h) = f16_values(seed, n);
            blob.push(1);
            blob.extend_from_slice(&(n as u32).to_le_bytes());
            h.iter()
                .for_each(|x| blob.extend_from_slice(&x.to_le_bytes()));
            (v, blob)
        } else {
            let v = values(seed, n);
            blob.push(2);
            blob.extend_from_slice(&(n as u32).to_le_bytes());
            v.iter()
                .for_each(|x| blob.extend_from_slice(&x.to_le_bytes()));
            (v, blob)
        }
    }

    fn head(op: u8, act: u8, ins: &[u32], y: u32) -> Vec<u8> {
        let mut r = vec![op, act, ins.len() as u8];
        ins.iter()
            .for_each(|i| r.extend_from_slice(&i.to_le_bytes()));
        r.extend_from_slice(&y.to_le_bytes());
        r
    }

    fn geom_bytes(g: [u16; 8]) -> Vec<u8> {
        g.iter().flat_map(|v| v.to_le_bytes()).collect()
    }

    /// A SAME-padded conv (or depthwise when `dw`) with a new output tensor.
    #[allow(clippy::too_many_arguments)]
    fn conv(&mut self, dw: bool, act: u8, x: u32, k: u16, s: u16, oc: u32, seed: u64) -> u32 {
        let xs = self.shape(x);
        let (oh, pt, pb) = same(xs.h, usize::from(k), usize::from(s));
        let (ow, pl, pr) = same(xs.w, usize::from(k), usize::from(s));
        let oc = if dw { xs.c as u32 } else { oc };
        let y = self.tensor(oh as u32, ow as u32, oc);
        let g = [k, k, s, s, pt as u16, pb as u16, pl as u16, pr as u16];
        let taps = usize::from(k) * usize::from(k);
        let nw = if dw {
            taps * xs.c
        } else {
            taps * xs.c * oc as usize
        };
        let (w, wb) = self.params(seed, nw);
        let (b, bb) = self.params(seed ^ 0xb1a5, oc as usize);
        let mut rec = Self::head(if dw { 2 } else { 1 }, act, &[x], y);
        rec.extend(Self::geom_bytes(g));
        rec.extend(wb);
        rec.extend(bb);
        let spec = Spec::Conv {
            dw,
            act,
            x,
            y,
            g,
            w,
            b,
        };
        self.layers.push((rec, spec));
        y
    }

    fn add(&mut self, act: u8, a: u32, b: u32) -> u32 {
        let s = self.shape(a);
        let y = self.tensor(s.h as u32, s.w as u32, s.c as u32);
        self.layers
            .push((Self::head(3, act, &[a, b], y), Spec::Add { act, a, b, y }));
        y
    }

    fn pool(&mut self, x: u32, k: u16, s: u16, same_pad: bool) -> u32 {
        let xs = self.shape(x);
        let (k_, s_) = (usize::from(k), usize::from(s));
        let (oh, pt, pb, ow, pl, pr) = if same_pad {
            let (oh, pt, pb) = same(xs.h, k_, s_);
            let (ow, pl, pr) = same(xs.w, k_, s_);
            (oh, pt, pb, ow, pl, pr)
        } else {
            (
                out_size(xs.h, k_, s_, 0, 0),
                0,
                0,
                out_size(xs.w, k_, s_, 0, 0),
                0,
                0,
            )
        };
        let y = self.tensor(oh as u32, ow as u32, xs.c as u32);
        let g = [k, k, s, s, pt as u16, pb as u16, pl as u16, pr as u16];
        let mut rec = Self::head(4, 0, &[x], y);
        rec.extend(Self::geom_bytes(g));
        self.layers.push((rec, Spec::Pool { act: 0, x, y, g }));
        y
    }

    fn mean(&mut self, x: u32) -> u32 {
        let c = self.shape(x).c as u32;
        let y = self.tensor(1, 1, c);
        self.layers
            .push((Self::head(5, 0, &[x], y), Spec::Mean { x, y }));
        y
    }

    fn fc(&mut self, act: u8, x: u32, n: u32, seed: u64) -> u32 {
        let n_in = self.shape(x).len();
        let y = self.tensor(1, 1, n);
        let (w, wb) = self.params(seed, n_in * n as usize);
        let (b, bb) = self.params(seed ^ 7, n as usize);
        let mut rec = Self::head(6, act, &[x], y);
        rec.extend(wb);
        rec.extend(bb);
        self.layers.push((rec, Spec::Fc { act, x, y, w, b }));
        y
    }

    fn logistic(&mut self, x: u32) -> u32 {
        let s = self.shape(x);
        let y = self.tensor(s.h as u32, s.w as u32, s.c as u32);
        self.layers
            .push((Self::head(7, 0, &[x], y), Spec::Logistic { x, y }));
        y
    }

    fn output(&mut self, name: &str, t: u32) {
        self.outputs.push((name.to_string(), t));
    }

    fn bytes(&self) -> Vec<u8> {
        let mut out = MAGIC.to_vec();
        out.extend_from_slice(&VERSION.to_le_bytes());
        out.extend_from_slice(&(self.tensors.len() as u32).to_le_bytes());
        for t in &self.tensors {
            t.iter()
                .for_each(|d| out.extend_from_slice(&d.to_le_bytes()));
        }
        out.extend_from_slice(&self.input.to_le_bytes());
        out.extend_from_slice(&(self.layers.len() as u32).to_le_bytes());
        for (rec, _) in &self.layers {
            out.extend_from_slice(rec);
        }
        out.extend_from_slice(&(self.outputs.len() as u32).to_le_bytes());
        for (name, t) in &self.outputs {
            out.extend_from_slice(&(name.len() as u16).to_le_bytes());
            out.extend_from_slice(name.as_bytes());
            out.extend_from_slice(&t.to_le_bytes());
        }
        out
    }

    /// Naive evaluation, every tensor in its own buffer: the outputs in order.
    fn reference(&self, input: &[f32]) -> Vec<Vec<f32>> {
        let act = |a: u8| [Activation::None, Activation::Relu, Activation::Relu6][a as usize];
        let geom = |g: [u16; 8]| {
            let f = g.map(usize::from);
            Geometry {
                kh: f[0],
                kw: f[1],
                sh: f[2],
                sw: f[3],
                pt: f[4],
                pb: f[5],
                pl: f[6],
                pr: f[7],
            }
        };
        let mut t: Vec<Vec<f32>> = vec![Vec::new(); self.tensors.len()];
        t[self.input as usize] = input.to_vec();
        for (_, spec) in &self.layers {
            let (y, v) = match spec {
                Spec::Conv {
                    dw,
                    act: a,
                    x,
                    y,
                    g,
                    w,
                    b,
                } => {
                    let (xs, ys, g) = (self.shape(*x), self.shape(*y), geom(*g));
                    let xv = &t[*x as usize];
                    let v = if *dw {
                        naive_depthwise(xv, xs, w, b, &g, act(*a), ys)
                    } else {
                        naive_conv(xv, xs, w, b, &g, act(*a), ys)
                    };
                    (*y, v)
                }
                Spec::Add {
                    act: a,
                    a: p,
                    b: q,
                    y,
                } => {
                    let v = t[*p as usize]
                        .iter()
                        .zip(&t[*q as usize])
                        .map(|(p, q)| act(*a).apply(p + q))
                        .collect();
                    (*y, v)
                }
                Spec::Pool { act: a, x, y, g } => {
                    let v = naive_max_pool(
                        &t[*x as usize],
                        self.shape(*x),
                        &geom(*g),
                        act(*a),
                        self.shape(*y),
                    );
                    (*y, v)
                }
                Spec::Mean { x, y } => {
                    let xs = self.shape(*x);
                    let v = (0..xs.c)
                        .map(|c| {
                            let mut s = 0.0f32;
                            for p in 0..xs.h * xs.w {
                                s += t[*x as usize][p * xs.c + c];
                            }
                            s / (xs.h * xs.w) as f32
                        })
                        .collect();
                    (*y, v)
                }
                Spec::Fc { act: a, x, y, w, b } => (*y, naive_fc(&t[*x as usize], w, b, act(*a))),
                Spec::Logistic { x, y } => {
                    let v = t[*x as usize]
                        .iter()
                        .map(|&a| 1.0 / (1.0 + libm::expf(-a)))
                        .collect();
                    (*y, v)
                }
            };
            t[y as usize] = v;
        }
        self.outputs
            .iter()
            .map(|(_, o)| t[*o as usize].clone())
            .collect()
    }
}

/// A miniature of the hand-landmark net: strided 3×3 conv, depthwise 3×3 and 5×5, 1×1
/// expansions and projections, a max-pool skip branch joined by an add, mean, two heads.
fn mini_net(f16: bool, seed: u64) -> Net {
    let mut n = Net {
        f16,
        ..Net::default()
    };
    let x = n.tensor(9, 7, 3);
    n.input = x;
    let t1 = n.conv(false, 2, x, 3, 2, 8, seed);
    let t2 = n.conv(true, 2, t1, 3, 1, 0, seed + 1);
    let t3 = n.conv(false, 0, t2, 1, 1, 6, seed + 2);
    let t4 = n.conv(false, 2, t3, 1, 1, 12, seed + 3);
    let t5 = n.conv(true, 2, t4, 5, 2, 0, seed + 4);
    let t6 = n.conv(false, 0, t5, 1, 1, 6, seed + 5);
    let t7 = n.pool(t3, 2, 2, true);
    let t8 = n.add(1, t6, t7);
    let t9 = n.mean(t8);
    let t10 = n.fc(0, t9, 5, seed + 6);
    let t11 = n.fc(0, t9, 1, seed + 7);
    let t12 = n.logistic(t11);
    n.output("landmarks", t10);
    n.output("presence", t12);
    n
}

fn run_and_compare(net: &Net, seed: u64) -> Result<(), TestCaseError> {
    let model = Model::from_bytes(&net.bytes()).map_err(|e| TestCaseError::fail(e.to_string()))?;
    let [h, w, c] = model.input_shape();
    let input = values(seed, h * w * c);
    let mut ws = Workspace::new(&model);
    model
        .run(&input, &mut ws)
        .map_err(|e| TestCaseError::fail(e.to_string()))?;
    let want = net.reference(&input);
    for (i, (name, _)) in net.outputs.iter().enumerate() {
        prop_assert_eq!(model.output_index(name), Some(i));
        prop_assert_eq!(bits(ws.output(i)), bits(&want[i]), "output {}", name);
    }
    Ok(())
}

#[test]
fn f16_conversion_is_exact_for_every_value() {
    for h in 0..=u16::MAX {
        let f = f16_to_f32(h);
        let (s, e, m) = (h >> 15, (h >> 10) & 0x1f, f64::from(h & 0x3ff));
        let mag = match e {
            0 => m * 2f64.powi(-24),
            31 => {
                if m == 0.0 {
                    f64::INFINITY
                } else {
                    assert!(f.is_nan(), "{h:#06x}");
                    continue;
                }
            }
            _ => (1.0 + m / 1024.0) * 2f64.powi(i32::from(e) - 15),
        };
        let want = if s == 1 { -mag } else { mag };
        assert_eq!(f64::from(f), want, "{h:#06x}");
        assert_eq!(f.is_sign_negative(), s == 1, "{h:#06x}");
    }
}

#[test]
fn mini_net_matches_reference_f32_and_f16() {
    for (f16, seed) in [(false, 1), (true, 2), (true, 99)] {
        let net = mini_net(f16, seed);
        run_and_compare(&net, seed ^ 0xfeed).unwrap();
        let model = Model::from_bytes(&net.bytes()).unwrap();
        assert_eq!(model.input_shape(), [9, 7, 3]);
        assert_eq!(
            model.output_names().collect::<Vec<_>>(),
            ["landmarks", "presence"]
        );
        assert_eq!(model.output_index("nope"), None);
        assert!(model.macs() > 0);
    }
}

#[test]
fn buffers_are_shared_but_outputs_survive() {
    let net = mini_net(false, 5);
    let model = Model::from_bytes(&net.bytes()).unwrap();
    let total: usize = net.tensors[1..]
        .iter()
        .map(|t| t.iter().product::<u32>() as usize)
        .sum();
    assert!(
        model.slot_len.iter().sum::<usize>() < total,
        "some buffers are reused"
    );
    assert!(model.workspace_len() >= model.slot_len.iter().sum::<usize>());
}

proptest! {
    #[test]
    fn random_graphs_match_reference(
        picks in prop::collection::vec((0u8..4, any::<u16>(), any::<u16>(), 0u8..3), 1..14),
        outs in prop::collection::vec(any::<u16>(), 1..4),
        seed in any::<u64>(),
        f16 in any::<bool>(),
    ) {
        // Same-shape layers reading random earlier tensors: long-lived skips, dead ends and
        // outputs that later layers still read, all of which the buffer plan must honour.
        let mut n = Net { f16, ..Net::default() };
        n.input = n.tensor(3, 2, 4);
        let mut avail = vec![n.input];
        for (k, &(op, a, b, act)) in picks.iter().enumerate() {
            let pa = avail[usize::from(a) % avail.len()];
            let pb = avail[usize::from(b) % avail.len()];
            let y = match op {
                0 => n.add(act, pa, pb),
                1 => n.logistic(pa),
                2 => n.conv(false, act, pa, 1, 1, 4, seed ^ k as u64),
                _ => n.conv(true, act, pa, 3, 1, 0, seed ^ k as u64),
            };
            avail.push(y);
        }
        let produced = &avail[1..];
        for (i, &o) in outs.iter().enumerate() {
            let t = produced[usize::from(o) % produced.len()];
            n.output(&std::format!("out{i}"), t);
        }
        run_and_compare(&n, seed)?;
    }

    #[test]
    fn mutated_models_never_panic(
        edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..5),
        cut in any::<prop::sample::Index>(),
        truncate in any::<bool>(),
        seed in 0u64..4,
    ) {
        let mut bytes = mini_net(seed % 2 == 0, seed).bytes();
        for (at, v) in &edits {
            let i = at.index(bytes.len());
            bytes[i] = *v;
        }
        if truncate {
            bytes.truncate(cut.index(bytes.len()));
        }
        if let Ok(model) = Model::from_bytes(&bytes) {
            // Bounded work only: a mutation may declare a large tensor.
            if model.workspace_len() < 1 << 16 && model.macs() < 1 << 20 {
                let [h, w, c] = model.input_shape();
                let mut ws = Workspace::new(&model);
                prop_assert!(model.run(&values(seed, h * w * c), &mut ws).is_ok());
                for i in 0..model.output_names().count() {
                    prop_assert!(!ws.output(i).is_empty());
                }
            }
        }
    }

    #[test]
    fn arbitrary_bytes_never_panic(
        body in prop::collection::vec(any::<u8>(), 0..200),
        header in any::<bool>(),
    ) {
        let mut bytes = Vec::new();
        if header {
            bytes.extend_from_slice(&MAGIC);
            bytes.extend_from_slice(&VERSION.to_le_bytes());
        }
        bytes.extend_from_slice(&body);
        let _ = Model::from_bytes(&bytes);
    }
}

#[test]
fn every_prefix_is_rejected() {
    let bytes = mini_net(true, 3).bytes();
    for n in 0..bytes.len() {
        assert!(Model::from_bytes(&bytes[..n]).is_err(), "prefix {n}");
    }
    assert!(Model::from_bytes(&bytes).is_ok());
}

/// A one-layer net `input [2, 2, 3] → op → output`, for the error cases.
fn one_layer(rec: Vec<u8>, tensors: &[[u32; 3]]) -> Vec<u8> {
    let mut n = Net {
        tensors: tensors.to_vec(),
        ..Net::default()
    };
    n.layers.push((rec, Spec::Mean { x: 0, y: 1 }));
    n.output("y", 1);
    n.bytes()
}

fn err(bytes: &[u8]) -> NnError {
    Model::from_bytes(bytes).expect_err("must be rejected")
}

#[test]
fn each_defect_has_its_error() {
    let good = mini_net(false, 1).bytes();
    assert!(matches!(err(&[]), NnError::Truncated { offset: 0, .. }));
    let mut b = good.clone();
    b[0] = b'X';
    assert!(matches!(err(&b), NnError::BadMagic { actual } if actual[0] == b'X'));
    let mut b = good.clone();
    b[6] = 9;
    assert_eq!(
        err(&b),
        NnError::Version {
            actual: 9,
            expected: 1
        }
    );
    let mut b = good.clone();
    b.push(0);
    assert_eq!(err(&b), NnError::TrailingBytes { count: 1 });

    let mean = Net::head(5, 0, &[0], 1);
    let sq = [[2, 2, 3], [1, 1, 3]];
    assert!(Model::from_bytes(&one_layer(mean.clone(), &sq)).is_ok());
    assert_eq!(
        err(&one_layer(mean.clone(), &[[2, 0, 3], [1, 1, 3]])),
        NnError::ZeroDimension { tensor: 0 }
    );
    assert!(matches!(
        err(&one_layer(mean.clone(), &[[4096, 4096, 2], [1, 1, 2]])),
        NnError::TooLarge { .. }
    ));
    assert_eq!(
        err(&one_layer(Net::head(5, 0, &[7], 1), &sq)),
        NnError::TensorIndex { index: 7, count: 2 }
    );
    assert_eq!(
        err(&one_layer(Net::head(9, 0, &[0], 1), &sq)),
        NnError::UnknownOp { layer: 0, code: 9 }
    );
    assert_eq!(
        err(&one_layer(Net::head(5, 3, &[0], 1), &sq)),
        NnError::UnknownActivation { layer: 0, code: 3 }
    );
    assert_eq!(
        err(&one_layer(Net::head(5, 0, &[0, 0], 1), &sq)),
        NnError::InputCount {
            layer: 0,
            actual: 2,
            expected: 1
        }
    );
    assert_eq!(
        err(&one_layer(Net::head(5, 0, &[1], 1), &sq)),
        NnError::NotYetComputed {
            layer: 0,
            tensor: 1
        }
    );
    assert_eq!(
        err(&one_layer(Net::head(5, 0, &[0], 0), &sq)),
        NnError::AlreadyComputed {
            layer: 0,
            tensor: 0
        }
    );
    assert_eq!(
        err(&one_layer(mean.clone(), &[[2, 2, 3], [1, 1, 4]])),
        NnError::Shape {
            layer: 0,
            tensor: 1,
            actual: [1, 1, 4],
            expected: [1, 1, 3]
        }
    );

    // Depthwise 3×3 on [2, 2, 3] → [2, 2, 3] with SAME pads (1, 1).
    let dw = |g: [u16; 8], dtype: u8, nw: u32, w: &[u8]| {
        let mut r = Net::head(2, 0, &[0], 1);
        r.extend(Net::geom_bytes(g));
        r.push(dtype);
        r.extend_from_slice(&nw.to_le_bytes());
        r.extend_from_slice(w);
        r.push(2);
        r.extend_from_slice(&3u32.to_le_bytes());
        r.extend_from_slice(&[0; 12]);
        one_layer(r, &[[2, 2, 3], [2, 2, 3]])
    };
    let g = [3, 3, 1, 1, 1, 1, 1, 1];
    assert!(Model::from_bytes(&dw(g, 2, 27, &[0; 108])).is_ok());
    assert_eq!(
        err(&dw([3, 3, 1, 1, 3, 1, 1, 1], 2, 27, &[0; 108])),
        NnError::Geometry {
            layer: 0,
            actual: [3, 3, 1, 1, 3, 1, 1, 1]
        }
    );
    assert!(matches!(
        err(&dw([3, 3, 0, 1, 1, 1, 1, 1], 2, 27, &[0; 108])),
        NnError::Geometry { .. }
    ));
    assert_eq!(
        err(&dw(g, 2, 26, &[0; 104])),
        NnError::ParamCount {
            layer: 0,
            actual: 26,
            expected: 27
        }
    );
    assert_eq!(
        err(&dw(g, 5, 27, &[0; 108])),
        NnError::UnknownDtype { layer: 0, code: 5 }
    );
    let mut inf = [0u8; 54];
    inf[10..12].copy_from_slice(&0x7c00u16.to_le_bytes());
    assert_eq!(err(&dw(g, 1, 27, &inf)), NnError::NonFinite { layer: 0 });
    // A huge declared count is a clean error, not an allocation.
    assert!(matches!(
        err(&dw(g, 2, u32::MAX, &[0; 8])),
        NnError::ParamCount { .. }
    ));

    // Outputs: repeated name, not UTF-8, naming the input.
    let mut n = mini_net(false, 1);
    n.output("landmarks", 1);
    assert_eq!(err(&n.bytes()), NnError::OutputName { output: 2 });
    let mut n = mini_net(false, 1);
    n.outputs[0].0 = "\u{7f}".to_string();
    let mut b = n.bytes();
    let pos = b.iter().rposition(|&x| x == 0x7f).unwrap();
    b[pos] = 0xff;
    assert_eq!(err(&b), NnError::OutputName { output: 0 });
    let mut n = mini_net(false, 1);
    n.output("x", 0);
    assert_eq!(
        err(&n.bytes()),
        NnError::OutputTensor {
            output: 2,
            tensor: 0
        }
    );
}

#[test]
fn run_rejects_wrong_input_and_foreign_workspace() {
    let a = Model::from_bytes(&mini_net(false, 1).bytes()).unwrap();
    let mut n = mini_net(false, 1);
    n.tensors[0] = [11, 7, 3];
    n.layers.clear();
    let t = n.conv(false, 0, 0, 3, 2, 8, 1);
    n.outputs = vec![("y".to_string(), t)];
    let b = Model::from_bytes(&n.bytes()).unwrap();
    let mut ws_b = Workspace::new(&b);
    let input = values(1, 9 * 7 * 3);
    assert_eq!(
        a.run(&input[1..], &mut Workspace::new(&a)),
        Err(NnError::InputLength {
            actual: 188,
            expected: 189
        })
    );
    assert_eq!(a.run(&input, &mut ws_b), Err(NnError::WorkspaceMismatch));
    assert!(Workspace::new(&a).output(2).is_empty());
}

#[test]
fn debug_output_is_a_summary() {
    let model = Model::from_bytes(&mini_net(false, 1).bytes()).unwrap();
    let s = std::format!("{model:?}");
    assert!(s.contains("layers: 12") && s.contains("landmarks"), "{s}");
    assert!(s.len() < 400, "no weights in Debug: {s}");
    let w = std::format!("{:?}", Workspace::new(&model));
    assert!(w.starts_with("Workspace") && w.len() < 400, "{w}");
}
