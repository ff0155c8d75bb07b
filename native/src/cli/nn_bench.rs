//! `hrc-station nn-bench`: times one forward pass of a `.hrcnn` model on a fixed input, so the
//! engine can be compared with other runtimes from outside (`scripts/nn-bench.sh` runs the
//! reference runtime on the same `.tflite` beside it).

use anyhow::{bail, Context, Result};
use hrc_core::nn::{Kernels, Model, Workspace};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// Arguments of `nn-bench`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The model (.hrcnn). Default: $HRC_MODEL, else models/hand_landmark_full.hrcnn.
    #[arg(long, value_name = "PATH")]
    model: Option<PathBuf>,
    /// Timed runs, after two untimed ones that warm the caches.
    #[arg(long, default_value_t = 50)]
    runs: u32,
    /// One JSON object on stdout: {"model","ms_per_run","ms_min","macs","runs","kernels"}.
    #[arg(long)]
    json: bool,
    /// The kernels to run: `portable`, `avx2`, or `all` (every set this CPU runs, their runs
    /// interleaved so a busy machine slows them alike; one line each). Default: the fastest.
    #[arg(long, value_parser = parse_kernels)]
    kernels: Option<KernelChoice>,
}

#[derive(Debug, Clone, Copy)]
enum KernelChoice {
    One(Kernels),
    All,
}

fn parse_kernels(name: &str) -> Result<KernelChoice, String> {
    if name == "all" {
        return Ok(KernelChoice::All);
    }
    [Kernels::Portable, Kernels::Avx2]
        .into_iter()
        .find(|k| k.name() == name)
        .map(KernelChoice::One)
        .ok_or_else(|| format!("unknown kernels {name:?}: use portable, avx2 or all"))
}

/// The fixed input every runtime gets: value `i` of the NHWC tensor is `(i·37 mod 251) / 250`,
/// the same pattern `core/benches/nn.rs` and `scripts/nn_bench.py` use.
#[must_use]
pub fn fixed_input(len: usize) -> Vec<f32> {
    (0..len).map(|i| ((i * 37 % 251) as f32) / 250.0).collect()
}

pub fn run(args: Args) -> Result<ExitCode> {
    if args.runs == 0 {
        bail!("--runs must be at least 1");
    }
    let path = match &args.model {
        Some(p) => p.clone(),
        None => {
            let paths = crate::model::default_model_paths();
            match paths.iter().find(|p| p.is_file()) {
                Some(p) => p.clone(),
                None => bail!(
                    "no model found ({}); run scripts/fetch-model.sh or pass --model PATH",
                    paths
                        .iter()
                        .map(|p| p.display().to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            }
        }
    };
    let bytes = std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?;
    let mut model = Model::from_bytes(&bytes)
        .with_context(|| format!("{} is not a usable .hrcnn model", path.display()))?;
    let sets: Vec<Kernels> = match args.kernels {
        None => vec![model.kernels()],
        Some(KernelChoice::One(k)) => vec![k],
        Some(KernelChoice::All) => Kernels::available().collect(),
    };
    let mut ws = Workspace::new(&model);
    let [h, w, c] = model.input_shape();
    let input = fixed_input(h * w * c);
    let mut times = vec![Vec::with_capacity(args.runs as usize); sets.len()];
    for run in 0..args.runs + 2 {
        for (&k, t) in sets.iter().zip(&mut times) {
            model.set_kernels(k)?;
            let start = Instant::now();
            model.run(std::hint::black_box(&input), &mut ws)?;
            // The first two runs of each set warm the caches.
            if run >= 2 {
                t.push(start.elapsed().as_secs_f64() * 1e3);
            }
        }
    }
    let name = path.display().to_string();
    for (k, times) in sets.iter().zip(&times) {
        let mean = times.iter().sum::<f64>() / times.len() as f64;
        let min = times.iter().copied().fold(f64::INFINITY, f64::min);
        if args.json {
            let v = serde_json::json!({
                "model": name,
                "ms_per_run": mean,
                "ms_min": min,
                "macs": model.macs(),
                "runs": args.runs,
                "kernels": k.name(),
            });
            println!("{v}");
        } else {
            println!(
                "{name}: {mean:.2} ms per run (min {min:.2}), {:.1} M multiply-adds, \
                 {:.2} GMAC/s, {} runs, {} kernels",
                model.macs() as f64 / 1e6,
                model.macs() as f64 / mean / 1e6,
                args.runs,
                k.name()
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
