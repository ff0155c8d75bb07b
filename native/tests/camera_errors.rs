//! Every camera start-up error path that can be reached without a camera.

use std::path::Path;

use hrc_station::camera::{Camera, CameraError, CameraRequest};

fn open(path: &Path) -> CameraError {
    match Camera::open(path, &CameraRequest::default()) {
        Ok(cam) => panic!("{} opened as a camera: {cam:?}", path.display()),
        Err(e) => e,
    }
}

#[test]
fn missing_device_says_plug_it_in() {
    let err = open(Path::new("/dev/video99"));
    assert!(matches!(err, CameraError::NotFound { .. }), "{err:?}");
    let msg = err.to_string();
    assert!(
        msg.contains("/dev/video99") && msg.contains("ls /dev/video*"),
        "{msg}"
    );
}

#[test]
fn dev_null_is_not_v4l2() {
    let err = open(Path::new("/dev/null"));
    assert!(matches!(err, CameraError::NotV4l2 { .. }), "{err:?}");
    assert!(err.to_string().contains("not a V4L2 video device"), "{err}");
}

#[test]
fn regular_file_is_not_v4l2() {
    let dir = std::env::temp_dir().join(format!("hrc-cam-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("video0");
    std::fs::write(&file, b"not a camera").unwrap();
    let err = open(&file);
    assert!(matches!(err, CameraError::NotV4l2 { .. }), "{err:?}");
    // A directory is not a device either.
    let err = open(&dir);
    assert!(matches!(err, CameraError::NotV4l2 { .. }), "{err:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn nul_in_path_is_an_error_not_a_panic() {
    use std::os::unix::ffi::OsStrExt;
    let p = std::ffi::OsStr::from_bytes(b"/dev/vid\0eo0");
    let err = open(Path::new(p));
    assert!(matches!(err, CameraError::InvalidPath { .. }), "{err:?}");
}
