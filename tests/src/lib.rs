//! Cross-crate test helpers: finding (or building) the browser's wasm module, and driving
//! its C ABI under wasmtime with the bindgen imports defined as traps, so a call into
//! JavaScript on the parity path fails loudly instead of diverging.

use anyhow::{anyhow, bail, Context, Result};
use std::path::{Path, PathBuf};
use std::process::Command;
use wasmtime::{Engine, Instance, Linker, Memory, Module, Store, TypedFunc};

/// The workspace root (the parent of this crate).
#[must_use]
pub fn workspace_root() -> PathBuf {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    here.parent()
        .map_or_else(|| here.to_path_buf(), Path::to_path_buf)
}

/// The cargo target directory the workspace builds into.
#[must_use]
pub fn target_dir() -> PathBuf {
    match std::env::var_os("CARGO_TARGET_DIR") {
        Some(d) => {
            let d = PathBuf::from(d);
            if d.is_absolute() {
                d
            } else {
                workspace_root().join(d)
            }
        }
        None => workspace_root().join("target"),
    }
}

/// The module the browser loads, written by `scripts/build-wasm.sh`.
#[must_use]
pub fn bindgen_module_path() -> PathBuf {
    workspace_root().join("www/pkg/hrc_wasm_bg.wasm")
}

/// The module cargo writes for `-p hrc-wasm --release --target wasm32-unknown-unknown`.
#[must_use]
pub fn cargo_module_path() -> PathBuf {
    target_dir().join("wasm32-unknown-unknown/release/hrc_wasm.wasm")
}

/// The `--config` that `scripts/build-wasm.sh` builds the module with: wasm SIMD for the
/// wasm32 target only (native builds keep their flags and cache). Both must build with the
/// same flags, or each would rebuild the other's output.
pub const WASM_SIMD_CONFIG: &str =
    r#"target.wasm32-unknown-unknown.rustflags=["-C", "target-feature=+simd128"]"#;

/// Whether the Rust standard library for wasm32-unknown-unknown is installed.
#[must_use]
pub fn wasm32_target_installed() -> bool {
    let rustc = std::env::var_os("RUSTC").unwrap_or_else(|| "rustc".into());
    let Ok(out) = Command::new(rustc).args(["--print", "sysroot"]).output() else {
        return false;
    };
    let sysroot = String::from_utf8_lossy(&out.stdout).trim().to_string();
    Path::new(&sysroot)
        .join("lib/rustlib/wasm32-unknown-unknown/lib")
        .is_dir()
}

/// Which module a test run loaded, and why.
#[derive(Debug, Clone)]
pub struct ModuleChoice {
    /// The file.
    pub path: PathBuf,
    /// A line for the test log.
    pub note: String,
}

fn modified(p: &Path) -> Option<std::time::SystemTime> {
    std::fs::metadata(p).and_then(|m| m.modified()).ok()
}

/// Builds `hrc-wasm` for wasm32 (a no-op when it is up to date) and picks the module to
/// test: `www/pkg/hrc_wasm_bg.wasm` when it exists and is not older than cargo's build
/// (so it holds the current code), else cargo's own output. `Ok(None)` when the wasm32
/// target is not installed.
pub fn locate_or_build_module() -> Result<Option<ModuleChoice>> {
    if !wasm32_target_installed() {
        return Ok(None);
    }
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let status = Command::new(cargo)
        .current_dir(workspace_root())
        .args([
            "build",
            "-p",
            "hrc-wasm",
            "--release",
            "--target",
            "wasm32-unknown-unknown",
            "--config",
            WASM_SIMD_CONFIG,
        ])
        .status()
        .context("running cargo to build hrc-wasm for wasm32")?;
    if !status.success() {
        bail!("cargo build -p hrc-wasm --target wasm32-unknown-unknown failed: {status}");
    }
    let raw = cargo_module_path();
    let pkg = bindgen_module_path();
    let (raw_t, pkg_t) = (modified(&raw), modified(&pkg));
    if raw_t.is_none() {
        bail!("cargo reported success but {} is missing", raw.display());
    }
    Ok(Some(match pkg_t {
        Some(p) if Some(p) >= raw_t => ModuleChoice {
            note: format!("loading the browser's module {}", pkg.display()),
            path: pkg,
        },
        Some(_) => ModuleChoice {
            note: format!(
                "{} is older than the current build (run scripts/build-wasm.sh); loading {}",
                pkg.display(),
                raw.display()
            ),
            path: raw,
        },
        None => ModuleChoice {
            note: format!(
                "{} is missing (run scripts/build-wasm.sh); loading {}",
                pkg.display(),
                raw.display()
            ),
            path: raw,
        },
    }))
}

/// `hrc_parts_detect`'s parameters: frame pointer, length, width, height, format, camera
/// JSON pointer and length.
type PartsDetectArgs = (u32, u32, u32, u32, u32, u32, u32);

/// One instance of the hrc-wasm module and its C ABI.
pub struct WasmSession {
    store: Store<()>,
    memory: Memory,
    alloc: TypedFunc<u32, u32>,
    free: TypedFunc<(u32, u32), ()>,
    process: TypedFunc<(u32, u32, u32, u32, u32), u32>,
    step: TypedFunc<(u32, u32), u32>,
    train: TypedFunc<(u32, u32), u32>,
    arm: TypedFunc<(u32, u32), u32>,
    load_model: TypedFunc<(u32, u32), i32>,
    reset_tracking: TypedFunc<(), ()>,
    set_background: TypedFunc<(u32, u32, u32, u32, u32), i32>,
    clear_background: TypedFunc<(), ()>,
    parts_load: TypedFunc<(u32, u32), u32>,
    parts_detect: TypedFunc<PartsDetectArgs, u32>,
    parts_scene: TypedFunc<(u64, u32, u32), u32>,
    assembly_new: TypedFunc<(u32, u32, u32, u32, u32, u32), u32>,
    assembly_load_model: TypedFunc<(u32, u32), i32>,
    assembly_push: TypedFunc<(u32, u32, u32, u32, u32), u32>,
    assembly_finish: TypedFunc<(), u32>,
    output_ptr: TypedFunc<(), u32>,
}

impl WasmSession {
    /// Compiles and instantiates the module at `path`; every import is a trap.
    pub fn load(path: &Path) -> Result<WasmSession> {
        let engine = Engine::default();
        let module = Module::from_file(&engine, path)
            .map_err(anyhow::Error::from)
            .with_context(|| format!("compiling {}", path.display()))?;
        Self::instantiate(&engine, &module)
    }

    /// Instantiates an already compiled module (each instance has its own session).
    pub fn instantiate(engine: &Engine, module: &Module) -> Result<WasmSession> {
        let mut linker: Linker<()> = Linker::new(engine);
        linker.define_unknown_imports_as_traps(module)?;
        let mut store = Store::new(engine, ());
        let instance: Instance = linker.instantiate(&mut store, module)?;
        let memory = instance
            .get_memory(&mut store, "memory")
            .ok_or_else(|| anyhow!("the module exports no memory"))?;
        Ok(WasmSession {
            alloc: instance.get_typed_func(&mut store, "hrc_alloc")?,
            free: instance.get_typed_func(&mut store, "hrc_free")?,
            process: instance.get_typed_func(&mut store, "hrc_process")?,
            step: instance.get_typed_func(&mut store, "hrc_protocol_step")?,
            train: instance.get_typed_func(&mut store, "hrc_training_step")?,
            arm: instance.get_typed_func(&mut store, "hrc_arm_packets")?,
            load_model: instance.get_typed_func(&mut store, "hrc_load_model")?,
            reset_tracking: instance.get_typed_func(&mut store, "hrc_reset_tracking")?,
            set_background: instance.get_typed_func(&mut store, "hrc_set_background")?,
            clear_background: instance.get_typed_func(&mut store, "hrc_clear_background")?,
            parts_load: instance.get_typed_func(&mut store, "hrc_parts_load")?,
            parts_detect: instance.get_typed_func(&mut store, "hrc_parts_detect")?,
            parts_scene: instance.get_typed_func(&mut store, "hrc_parts_scene")?,
            assembly_new: instance.get_typed_func(&mut store, "hrc_assembly_new")?,
            assembly_load_model: instance.get_typed_func(&mut store, "hrc_assembly_load_model")?,
            assembly_push: instance.get_typed_func(&mut store, "hrc_assembly_push")?,
            assembly_finish: instance.get_typed_func(&mut store, "hrc_assembly_finish")?,
            output_ptr: instance.get_typed_func(&mut store, "hrc_output_ptr")?,
            memory,
            store,
        })
    }

    /// Copies `bytes` into a buffer from `hrc_alloc`: its pointer and length (free it
    /// with `hrc_free`).
    fn write_input(&mut self, bytes: &[u8], what: &str) -> Result<(u32, u32)> {
        let len =
            u32::try_from(bytes.len()).with_context(|| format!("{what} larger than 4 GiB"))?;
        let ptr = self.alloc.call(&mut self.store, len)?;
        if ptr == 0 && len > 0 {
            bail!("hrc_alloc({len}) returned null");
        }
        self.memory.write(&mut self.store, ptr as usize, bytes)?;
        Ok((ptr, len))
    }

    fn with_input(
        &mut self,
        bytes: &[u8],
        call: impl FnOnce(&mut Self, u32, u32) -> Result<u32>,
    ) -> Result<Vec<u8>> {
        let (ptr, len) = self.write_input(bytes, "input")?;
        let n = call(self, ptr, len)?;
        let out = self.output(n)?;
        self.free.call(&mut self.store, (ptr, len))?;
        Ok(out)
    }

    fn output(&mut self, n: u32) -> Result<Vec<u8>> {
        let p = self.output_ptr.call(&mut self.store, ())?;
        let mut out = vec![0u8; n as usize];
        self.memory.read(&self.store, p as usize, &mut out)?;
        Ok(out)
    }

    /// `hrc_process` on a packed frame: the JSON it returned.
    pub fn process(
        &mut self,
        data: &[u8],
        width: u32,
        height: u32,
        format: u32,
    ) -> Result<Vec<u8>> {
        self.with_input(data, |s, ptr, len| {
            Ok(s.process
                .call(&mut s.store, (ptr, len, width, height, format))?)
        })
    }

    /// `hrc_process` with a pointer and length the host makes up (for bad-input tests).
    pub fn process_raw(
        &mut self,
        ptr: u32,
        len: u32,
        width: u32,
        height: u32,
        format: u32,
    ) -> Result<Vec<u8>> {
        let n = self
            .process
            .call(&mut self.store, (ptr, len, width, height, format))?;
        self.output(n)
    }

    /// `hrc_training_step` on one JSON input: the JSON it returned.
    pub fn training_step(&mut self, input: &[u8]) -> Result<Vec<u8>> {
        self.with_input(input, |s, ptr, len| {
            Ok(s.train.call(&mut s.store, (ptr, len))?)
        })
    }

    /// `hrc_protocol_step` on one JSON input: the JSON it returned.
    pub fn protocol_step(&mut self, input: &[u8]) -> Result<Vec<u8>> {
        self.with_input(input, |s, ptr, len| {
            Ok(s.step.call(&mut s.store, (ptr, len))?)
        })
    }

    /// `hrc_arm_packets` on one JSON arm input: the JSON it returned.
    pub fn arm_packets(&mut self, input: &[u8]) -> Result<Vec<u8>> {
        self.with_input(input, |s, ptr, len| {
            Ok(s.arm.call(&mut s.store, (ptr, len))?)
        })
    }

    /// `hrc_parts_load` on one JSON library input: the JSON it returned.
    pub fn parts_load(&mut self, input: &[u8]) -> Result<Vec<u8>> {
        self.with_input(input, |s, ptr, len| {
            Ok(s.parts_load.call(&mut s.store, (ptr, len))?)
        })
    }

    /// `hrc_parts_detect` on a packed frame and a camera calibration's JSON (empty: none):
    /// the JSON it returned.
    pub fn parts_detect(
        &mut self,
        data: &[u8],
        width: u32,
        height: u32,
        format: u32,
        camera: &[u8],
    ) -> Result<Vec<u8>> {
        let (cptr, clen) = self.write_input(camera, "calibration")?;
        let out = self.with_input(data, |s, ptr, len| {
            Ok(s.parts_detect
                .call(&mut s.store, (ptr, len, width, height, format, cptr, clen))?)
        })?;
        self.free.call(&mut self.store, (cptr, clen))?;
        Ok(out)
    }

    /// `hrc_parts_detect` with pointers and lengths the host makes up (for bad-input tests).
    #[allow(clippy::too_many_arguments)]
    pub fn parts_detect_raw(
        &mut self,
        ptr: u32,
        len: u32,
        width: u32,
        height: u32,
        format: u32,
        camera_ptr: u32,
        camera_len: u32,
    ) -> Result<Vec<u8>> {
        let n = self.parts_detect.call(
            &mut self.store,
            (ptr, len, width, height, format, camera_ptr, camera_len),
        )?;
        self.output(n)
    }

    /// `hrc_parts_scene`: the bytes it returned (header length, header JSON, RGB, depth).
    pub fn parts_scene(&mut self, seed: u64, width: u32, height: u32) -> Result<Vec<u8>> {
        let n = self
            .parts_scene
            .call(&mut self.store, (seed, width, height))?;
        self.output(n)
    }

    /// `hrc_assembly_new` on parameters, features and a camera (each may be empty): the
    /// JSON it returned.
    pub fn assembly_new(
        &mut self,
        params: &[u8],
        features: &[u8],
        camera: &[u8],
    ) -> Result<Vec<u8>> {
        let (pp, pl) = self.write_input(params, "params")?;
        let (fp, fl) = self.write_input(features, "features")?;
        let (cp, cl) = self.write_input(camera, "camera")?;
        let n = self
            .assembly_new
            .call(&mut self.store, (pp, pl, fp, fl, cp, cl))?;
        let out = self.output(n)?;
        for (p, l) in [(pp, pl), (fp, fl), (cp, cl)] {
            self.free.call(&mut self.store, (p, l))?;
        }
        Ok(out)
    }

    /// `hrc_assembly_load_model`: `Ok(None)` when installed, else the error report's JSON.
    pub fn assembly_load_model(&mut self, bytes: &[u8]) -> Result<Option<Vec<u8>>> {
        let f = self.assembly_load_model.clone();
        self.load_call(&f, bytes, "hrc_assembly_load_model")
    }

    /// `hrc_assembly_push` on a packed frame: the JSON it returned.
    pub fn assembly_push(
        &mut self,
        data: &[u8],
        width: u32,
        height: u32,
        format: u32,
    ) -> Result<Vec<u8>> {
        self.with_input(data, |s, ptr, len| {
            Ok(s.assembly_push
                .call(&mut s.store, (ptr, len, width, height, format))?)
        })
    }

    /// `hrc_assembly_finish`: the JSON it returned.
    pub fn assembly_finish(&mut self) -> Result<Vec<u8>> {
        let n = self.assembly_finish.call(&mut self.store, ())?;
        self.output(n)
    }

    /// `hrc_load_model` on a model file's bytes: `Ok(None)` when installed, else the error
    /// report's JSON.
    pub fn load_model(&mut self, bytes: &[u8]) -> Result<Option<Vec<u8>>> {
        let f = self.load_model.clone();
        self.load_call(&f, bytes, "hrc_load_model")
    }

    /// A model-loading call on `bytes`: `Ok(None)` when it returned 0, else the error
    /// report's JSON.
    fn load_call(
        &mut self,
        f: &TypedFunc<(u32, u32), i32>,
        bytes: &[u8],
        what: &str,
    ) -> Result<Option<Vec<u8>>> {
        let (ptr, len) = self.write_input(bytes, "model")?;
        let n = f.call(&mut self.store, (ptr, len))?;
        self.free.call(&mut self.store, (ptr, len))?;
        match u32::try_from(n) {
            Ok(0) => Ok(None),
            Ok(n) => Ok(Some(self.output(n)?)),
            Err(_) => bail!("{what} returned {n}"),
        }
    }

    /// `hrc_set_background` on a packed frame: `Ok(None)` when the reference was set, else
    /// the error report's JSON.
    pub fn set_background(
        &mut self,
        data: &[u8],
        width: u32,
        height: u32,
        format: u32,
    ) -> Result<Option<Vec<u8>>> {
        let (ptr, len) = self.write_input(data, "frame")?;
        let n = self
            .set_background
            .call(&mut self.store, (ptr, len, width, height, format))?;
        self.free.call(&mut self.store, (ptr, len))?;
        self.report(n, "hrc_set_background")
    }

    /// `hrc_set_background` with a pointer and length the host makes up (for bad-input
    /// tests).
    pub fn set_background_raw(
        &mut self,
        ptr: u32,
        len: u32,
        width: u32,
        height: u32,
        format: u32,
    ) -> Result<Option<Vec<u8>>> {
        let n = self
            .set_background
            .call(&mut self.store, (ptr, len, width, height, format))?;
        self.report(n, "hrc_set_background")
    }

    /// `hrc_clear_background`.
    pub fn clear_background(&mut self) -> Result<()> {
        Ok(self.clear_background.call(&mut self.store, ())?)
    }

    /// The result of a call returning 0 for success or an error report's length.
    fn report(&mut self, n: i32, what: &str) -> Result<Option<Vec<u8>>> {
        match u32::try_from(n) {
            Ok(0) => Ok(None),
            Ok(n) => Ok(Some(self.output(n)?)),
            Err(_) => bail!("{what} returned {n}"),
        }
    }

    /// `hrc_reset_tracking`.
    pub fn reset_tracking(&mut self) -> Result<()> {
        Ok(self.reset_tracking.call(&mut self.store, ())?)
    }
}
