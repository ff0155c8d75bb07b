//! The plain C ABI over one module-wide [`Session`]: what wasmtime calls in the parity tests,
//! on the very `.wasm` file the browser loads. It never calls into JavaScript.
//!
//! Protocol: `hrc_alloc` a buffer, write the input into it, call `hrc_process`,
//! `hrc_protocol_step`, `hrc_training_step` or `hrc_arm_packets` (each returns the output's
//! length), read that many bytes at `hrc_output_ptr()`, `hrc_free` the input. The output
//! stays valid until the next call.
//! Bad input gives a JSON `{"error": {"kind", "message"}}` object, never a trap.
//!
//! `hrc_set_background` takes a frame (as `hrc_process` takes it) as the reference of the
//! empty scene for every later `hrc_process`, `hrc_clear_background` forgets it.
//!
//! The assembly-parts path: `hrc_parts_load` builds a library of the built-in parts from a
//! JSON template spec, `hrc_parts_detect` finds its parts in a frame (with an optional
//! camera calibration), `hrc_parts_scene` renders a synthetic table scene to test them on.
//!
//! The assembly understanding: `hrc_assembly_new` (parameters, features, camera),
//! `hrc_assembly_load_model`, `hrc_assembly_push` per frame, `hrc_assembly_finish`.
//!
//! `hrc_load_model` installs the learned second stage (a `hand_landmark_*.hrcnn` file's
//! bytes) for every later `hrc_process`; without it the recogniser is the classical
//! pipeline alone, as before. `hrc_reset_tracking` makes the next frame a fresh search.

use crate::session::{CallError, Session};
use std::alloc::Layout;
use std::cell::RefCell;

thread_local! {
    // wasm32-unknown-unknown is single-threaded: this is the module's one session.
    static SESSION: RefCell<Session> = RefCell::new(Session::default());
}

fn layout(len: u32) -> Option<Layout> {
    Layout::from_size_align(usize::try_from(len).ok()?, 1).ok()
}

/// Allocates `len` bytes in the module's memory for an input; null if that is impossible.
/// A zero length gives a non-null pointer that must not be read.
#[no_mangle]
pub extern "C" fn hrc_alloc(len: u32) -> *mut u8 {
    match layout(len) {
        Some(_) if len == 0 => std::ptr::NonNull::<u8>::dangling().as_ptr(),
        // SAFETY: the layout has a non-zero size.
        Some(l) => unsafe { std::alloc::alloc(l) },
        None => std::ptr::null_mut(),
    }
}

/// Frees a buffer from [`hrc_alloc`].
///
/// # Safety
/// `ptr` must come from `hrc_alloc(len)` with this same `len` and not be freed already
/// (null or a zero length is ignored).
#[no_mangle]
pub unsafe extern "C" fn hrc_free(ptr: *mut u8, len: u32) {
    if ptr.is_null() || len == 0 {
        return;
    }
    if let Some(l) = layout(len) {
        // SAFETY: per the contract, `ptr` was allocated with exactly this layout.
        unsafe { std::alloc::dealloc(ptr, l) }
    }
}

/// Makes the input slice; `None` for a null pointer with a non-zero length.
///
/// # Safety
/// A non-null `ptr` must be valid for reads of `len` bytes for the returned lifetime.
unsafe fn input<'a>(ptr: *const u8, len: u32) -> Result<&'a [u8], CallError> {
    if len == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return Err(CallError::NullInput { len });
    }
    let n = usize::try_from(len).map_err(|_| CallError::NullInput { len })?;
    // SAFETY: non-null and, per the caller's contract, valid for `n` bytes.
    Ok(unsafe { std::slice::from_raw_parts(ptr, n) })
}

/// Runs `load` on the input at `ptr`: 0 when it took, else the error report's length.
///
/// # Safety
/// `ptr` must be null or valid for reads of `len` bytes.
unsafe fn load_call(
    ptr: *const u8,
    len: u32,
    load: impl FnOnce(&mut Session, &[u8]) -> Result<(), usize>,
) -> i32 {
    // SAFETY: forwarded contract.
    let data = unsafe { input(ptr, len) };
    let n = with_session(|s| {
        let r = match data {
            Ok(d) => load(s, d),
            Err(e) => Err(s.fail(&e)),
        };
        // An error report is never empty, so 0 can only mean success.
        r.err().unwrap_or(0)
    });
    i32::try_from(n).unwrap_or(i32::MAX)
}

fn with_session(f: impl FnOnce(&mut Session) -> usize) -> u32 {
    let n = SESSION.with(|s| match s.try_borrow_mut() {
        Ok(mut s) => f(&mut s),
        // Unreachable from a single-threaded host that does not re-enter; still no panic.
        Err(_) => 0,
    });
    u32::try_from(n).unwrap_or(u32::MAX)
}

/// Runs the recogniser on a packed frame (`format`: 0 RGB, 1 RGBA, 2 BGRA, 3 YUYV) held at
/// `ptr`; the output is the observation's JSON. Returns the output's length.
///
/// # Safety
/// `ptr` must be null or valid for reads of `len` bytes (e.g. from [`hrc_alloc`]).
#[no_mangle]
pub unsafe extern "C" fn hrc_process(
    ptr: *const u8,
    len: u32,
    width: u32,
    height: u32,
    format: u32,
) -> u32 {
    // SAFETY: forwarded contract.
    let data = unsafe { input(ptr, len) };
    with_session(|s| match data {
        Ok(d) => s.process(d, width, height, format),
        Err(e) => s.fail(&e),
    })
}

/// Installs the landmark model held at `ptr` (the bytes of a `hand_landmark_*.hrcnn`
/// file) as the recogniser's learned second stage. Returns 0 when it was installed;
/// otherwise the length of an error report (kind `bad_model` or `null_input`) at
/// [`hrc_output_ptr`], and the recogniser keeps whatever model it had.
///
/// # Safety
/// `ptr` must be null or valid for reads of `len` bytes (e.g. from [`hrc_alloc`]).
#[no_mangle]
pub unsafe extern "C" fn hrc_load_model(ptr: *const u8, len: u32) -> i32 {
    // SAFETY: forwarded contract.
    unsafe { load_call(ptr, len, Session::load_model) }
}

/// Forgets the tracked hand: the next `hrc_process` searches the frame from scratch (call
/// it between unrelated images). A no-op without a model.
#[no_mangle]
pub extern "C" fn hrc_reset_tracking() {
    with_session(|s| {
        s.reset_tracking();
        0
    });
}

/// Takes the packed frame at `ptr` (`format` as for [`hrc_process`]) as the reference of
/// the empty scene: later frames of its size are read against it (their observation's
/// `mask.background` says whether it was used). Returns 0 when it was set; otherwise the
/// length of an error report (kind `bad_frame`, `unknown_format` or `null_input`) at
/// [`hrc_output_ptr`], and the reference stays as it was.
///
/// # Safety
/// `ptr` must be null or valid for reads of `len` bytes (e.g. from [`hrc_alloc`]).
#[no_mangle]
pub unsafe extern "C" fn hrc_set_background(
    ptr: *const u8,
    len: u32,
    width: u32,
    height: u32,
    format: u32,
) -> i32 {
    // SAFETY: forwarded contract.
    let data = unsafe { input(ptr, len) };
    let n = with_session(|s| {
        let r = match data {
            Ok(d) => s.set_background(d, width, height, format),
            Err(e) => Err(s.fail(&e)),
        };
        // An error report is never empty, so 0 can only mean success.
        r.err().unwrap_or(0)
    });
    i32::try_from(n).unwrap_or(i32::MAX)
}

/// Forgets the reference of the empty scene: later frames are read on colour alone.
#[no_mangle]
pub extern "C" fn hrc_clear_background() {
    with_session(|s| {
        s.clear_background();
        0
    });
}

/// Applies one JSON protocol input (see [`crate::ProtocolInput`]) held at `ptr`; the
/// output is the [`crate::ProtocolOutput`] JSON. Returns the output's length.
///
/// # Safety
/// `ptr` must be null or valid for reads of `len` bytes (e.g. from [`hrc_alloc`]).
#[no_mangle]
pub unsafe extern "C" fn hrc_protocol_step(ptr: *const u8, len: u32) -> u32 {
    // SAFETY: forwarded contract.
    let data = unsafe { input(ptr, len) };
    with_session(|s| match data {
        Ok(d) => s.protocol_step(d),
        Err(e) => s.fail(&e),
    })
}

/// Applies one JSON practice input (see [`crate::session::TrainingInput`]) held at `ptr`;
/// the output is the [`crate::session::TrainingOutput`] JSON. Returns the output's length.
///
/// # Safety
/// `ptr` must be null or valid for reads of `len` bytes (e.g. from [`hrc_alloc`]).
#[no_mangle]
pub unsafe extern "C" fn hrc_training_step(ptr: *const u8, len: u32) -> u32 {
    // SAFETY: forwarded contract.
    let data = unsafe { input(ptr, len) };
    with_session(|s| match data {
        Ok(d) => s.training_step(d),
        Err(e) => s.fail(&e),
    })
}

/// Turns one JSON arm input (see [`crate::session::ArmInput`]: the planner's arm commands)
/// held at `ptr` into the servo instruction packets the station sends for each, as the
/// [`crate::session::ArmOutput`] JSON. Returns the output's length.
///
/// # Safety
/// `ptr` must be null or valid for reads of `len` bytes (e.g. from [`hrc_alloc`]).
#[no_mangle]
pub unsafe extern "C" fn hrc_arm_packets(ptr: *const u8, len: u32) -> u32 {
    // SAFETY: forwarded contract.
    let data = unsafe { input(ptr, len) };
    with_session(|s| match data {
        Ok(d) => s.arm_packets(d),
        Err(e) => s.fail(&e),
    })
}

/// Builds the parts library from one JSON [`crate::parts::PartsLoadInput`] held at `ptr`
/// (`{"parts": ["gear", "shaft", "base"], "subdivisions": 2, "max_tilt_deg": 24,
/// "inplane_step_deg": 30}`): the built-in parts' templates rendered by the core exactly as
/// the native `parts detect` renders them. The output is the
/// [`crate::parts::LibrarySummary`] JSON (templates per part) or an error report (kinds
/// `bad_json`, `unknown_part`, `bad_spec`, `empty_library`, `null_input`), which keeps the
/// library as it was. Returns the output's length.
///
/// # Safety
/// `ptr` must be null or valid for reads of `len` bytes (e.g. from [`hrc_alloc`]).
#[no_mangle]
pub unsafe extern "C" fn hrc_parts_load(ptr: *const u8, len: u32) -> u32 {
    // SAFETY: forwarded contract.
    let data = unsafe { input(ptr, len) };
    with_session(|s| match data {
        Ok(d) => s.parts_load(d),
        Err(e) => s.fail(&e),
    })
}

/// Finds the loaded library's parts in a packed frame held at `ptr` (`width`, `height`,
/// `format` as for [`hrc_process`]); `camera_ptr` holds `camera_len` bytes of camera
/// calibration JSON (the `camera.json` of `assembly render`; a zero length: none, so no
/// table poses). The output is the [`crate::parts::PartsOutput`] JSON, every float exact
/// (equal bytes mean equal bits), or an error report (kinds `bad_frame`, `unknown_format`,
/// `bad_json`, `bad_camera`, `no_library`, `null_input`). Returns the output's length.
///
/// # Safety
/// `ptr` and `camera_ptr` must each be null or valid for reads of `len` and `camera_len`
/// bytes (e.g. from [`hrc_alloc`]).
#[no_mangle]
pub unsafe extern "C" fn hrc_parts_detect(
    ptr: *const u8,
    len: u32,
    width: u32,
    height: u32,
    format: u32,
    camera_ptr: *const u8,
    camera_len: u32,
) -> u32 {
    // SAFETY: forwarded contract.
    let data = unsafe { input(ptr, len) };
    // SAFETY: forwarded contract.
    let camera = unsafe { input(camera_ptr, camera_len) };
    with_session(|s| match (data, camera) {
        (Ok(d), Ok(c)) => s.parts_detect(d, width, height, format, c),
        (Err(e), _) | (_, Err(e)) => s.fail(&e),
    })
}

/// Renders the synthetic table scene `TableScene::sample(seed, width, height)` of the
/// core: the output is a u32 little-endian length, that many bytes of
/// [`crate::parts::SceneHeader`] JSON (camera, placements, ground truth), the RGB8 pixels,
/// the depth (u16 little-endian millimetres); or an error report (kind `bad_size`).
/// Returns the output's length.
#[no_mangle]
pub extern "C" fn hrc_parts_scene(seed: u64, width: u32, height: u32) -> u32 {
    with_session(|s| s.parts_scene(seed, width, height))
}

/// Starts the assembly understanding: `params` (an assembly parameter file's JSON; a zero
/// length: the shipped one), `features` (`hand`, `parts` or `both`) and `camera` (a camera
/// calibration's JSON; a zero length: the default table camera scaled to each frame). The
/// output is `{"features", "delay", "parts"}` or an error report (kinds `bad_params`,
/// `unknown_features`, `missing_model`, `bad_json`, `bad_camera`, `null_input`); an error
/// keeps the session there was. Returns the output's length.
///
/// # Safety
/// Each pointer must be null or valid for reads of its length (e.g. from [`hrc_alloc`]).
#[no_mangle]
pub unsafe extern "C" fn hrc_assembly_new(
    params_ptr: *const u8,
    params_len: u32,
    features_ptr: *const u8,
    features_len: u32,
    camera_ptr: *const u8,
    camera_len: u32,
) -> u32 {
    // SAFETY: forwarded contract.
    let params = unsafe { input(params_ptr, params_len) };
    // SAFETY: forwarded contract.
    let features = unsafe { input(features_ptr, features_len) };
    // SAFETY: forwarded contract.
    let camera = unsafe { input(camera_ptr, camera_len) };
    with_session(|s| match (params, features, camera) {
        (Ok(p), Ok(f), Ok(c)) => s.assembly_new(p, f, c),
        (Err(e), _, _) | (_, Err(e), _) | (_, _, Err(e)) => s.fail(&e),
    })
}

/// Installs the hand landmark model held at `ptr` in the assembly session. Returns 0 when
/// it was installed; otherwise the length of an error report (kinds `bad_model`,
/// `no_assembly`, `null_input`).
///
/// # Safety
/// `ptr` must be null or valid for reads of `len` bytes (e.g. from [`hrc_alloc`]).
#[no_mangle]
pub unsafe extern "C" fn hrc_assembly_load_model(ptr: *const u8, len: u32) -> i32 {
    // SAFETY: forwarded contract.
    unsafe { load_call(ptr, len, Session::assembly_load_model) }
}

/// Pushes the packed frame at `ptr` (`format` as for [`hrc_process`]) to the assembly
/// session: the output is `{"result": {"class", "frame", "p"} | null, "parts": [{"part",
/// "visibility", "visible", "box"}], "landmarks": [[x, y], …] | null}` or an error report
/// (kinds `bad_frame`, `unknown_format`, `no_hand_model`, `no_assembly`, `null_input`).
/// Returns the output's length.
///
/// # Safety
/// `ptr` must be null or valid for reads of `len` bytes (e.g. from [`hrc_alloc`]).
#[no_mangle]
pub unsafe extern "C" fn hrc_assembly_push(
    ptr: *const u8,
    len: u32,
    width: u32,
    height: u32,
    format: u32,
) -> u32 {
    // SAFETY: forwarded contract.
    let data = unsafe { input(ptr, len) };
    with_session(|s| match data {
        Ok(d) => s.assembly_push(d, width, height, format),
        Err(e) => s.fail(&e),
    })
}

/// Ends the assembly session's take: the output is `{"results": [...], "segments":
/// [{"segment": …}, …]}` (the held-back frames, the task segments as `assembly understand
/// --json` prints them) or an error report (kind `no_assembly`); the next push starts a new
/// take. Returns the output's length.
#[no_mangle]
pub extern "C" fn hrc_assembly_finish() -> u32 {
    with_session(Session::assembly_finish)
}

/// Where the output of the last call starts (its length was that call's return value).
#[no_mangle]
pub extern "C" fn hrc_output_ptr() -> *const u8 {
    SESSION.with(|s| match s.try_borrow() {
        Ok(s) => s.output().as_ptr(),
        Err(_) => std::ptr::null(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn output(n: u32) -> String {
        // SAFETY: the output buffer holds `n` bytes until the next call.
        let b = unsafe { std::slice::from_raw_parts(hrc_output_ptr(), n as usize) };
        String::from_utf8(b.to_vec()).unwrap()
    }

    #[test]
    fn alloc_process_free() {
        let (w, h) = (32u32, 24u32);
        let len = w * h * 4;
        let p = hrc_alloc(len);
        assert!(!p.is_null());
        // SAFETY: `p` holds `len` bytes.
        unsafe { std::ptr::write_bytes(p, 40, len as usize) };
        // SAFETY: as above.
        let n = unsafe { hrc_process(p, len, w, h, 1) };
        let s = output(n);
        assert!(s.starts_with("{\"width\":32,\"height\":24"), "{s}");
        // Truncated: one byte short.
        // SAFETY: as above; `len - 1` bytes are readable.
        let n = unsafe { hrc_process(p, len - 1, w, h, 1) };
        assert!(output(n).contains("\"bad_frame\""));
        // SAFETY: allocated above with this length.
        unsafe { hrc_free(p, len) };
    }

    #[test]
    fn bad_model_bytes_are_an_error_report() {
        let bytes = b"not a model";
        let len = bytes.len() as u32;
        let p = hrc_alloc(len);
        // SAFETY: `p` holds `len` bytes.
        unsafe { std::ptr::copy_nonoverlapping(bytes.as_ptr(), p, bytes.len()) };
        // SAFETY: as above.
        let n = unsafe { hrc_load_model(p, len) };
        assert!(n > 0);
        let s = output(n as u32);
        assert!(s.contains("\"bad_model\""), "{s}");
        // SAFETY: a null pointer is allowed by the contract.
        let n = unsafe { hrc_load_model(std::ptr::null(), 4) };
        assert!(output(n as u32).contains("\"null_input\""));
        // SAFETY: allocated above with this length.
        unsafe { hrc_free(p, len) };
        hrc_reset_tracking();
    }

    #[test]
    fn a_background_is_set_used_refused_and_cleared() {
        let (w, h) = (32u32, 24u32);
        let len = w * h * 3;
        let p = hrc_alloc(len);
        // SAFETY: `p` holds `len` bytes.
        unsafe { std::ptr::write_bytes(p, 60, len as usize) };
        // SAFETY: as above.
        assert_eq!(unsafe { hrc_set_background(p, len, w, h, 0) }, 0);
        // SAFETY: as above.
        let n = unsafe { hrc_process(p, len, w, h, 0) };
        assert!(
            output(n).contains("\"background\":\"used\""),
            "{}",
            output(n)
        );
        // A frame of the wrong length, an unknown format, a null pointer: refused, and the
        // reference is kept.
        // SAFETY: as above; `len - 1` bytes are readable.
        let n = unsafe { hrc_set_background(p, len - 1, w, h, 0) };
        assert!(n > 0 && output(n as u32).contains("\"bad_frame\""));
        // SAFETY: as above.
        let n = unsafe { hrc_set_background(p, len, w, h, 8) };
        assert!(n > 0 && output(n as u32).contains("\"unknown_format\""));
        // SAFETY: a null pointer is allowed by the contract.
        let n = unsafe { hrc_set_background(std::ptr::null(), 4, 1, 1, 0) };
        assert!(n > 0 && output(n as u32).contains("\"null_input\""));
        // SAFETY: as above.
        let n = unsafe { hrc_process(p, len, w, h, 0) };
        assert!(
            output(n).contains("\"background\":\"used\""),
            "{}",
            output(n)
        );
        hrc_clear_background();
        // SAFETY: as above.
        let n = unsafe { hrc_process(p, len, w, h, 0) };
        assert!(
            output(n).contains("\"background\":\"none\""),
            "{}",
            output(n)
        );
        // SAFETY: allocated above with this length.
        unsafe { hrc_free(p, len) };
    }

    #[test]
    fn null_and_empty_inputs_are_errors() {
        // SAFETY: a null pointer is allowed by the contract.
        let n = unsafe { hrc_process(std::ptr::null(), 12, 2, 2, 0) };
        assert!(output(n).contains("\"null_input\""));
        // SAFETY: as above.
        let n = unsafe { hrc_protocol_step(std::ptr::null(), 0) };
        assert!(output(n).contains("\"bad_json\""));
        let p = hrc_alloc(0);
        assert!(!p.is_null());
        // SAFETY: zero length is ignored.
        unsafe { hrc_free(p, 0) };
    }
}
