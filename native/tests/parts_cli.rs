//! The parts commands end to end, as a user runs them: `assembly render` writes scenes with
//! truth and camera, `parts templates` writes templates, `parts detect` reads both; bad
//! files get a message, never a panic.

mod cli_util;
use cli_util::station;

use std::path::{Path, PathBuf};
use std::process::Command;

fn scratch(name: &str) -> PathBuf {
    cli_util::scratch("parts-cli", name)
}

fn run_ok(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{cmd:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn render_templates_and_detect_work_together() {
    let dir = scratch("e2e");
    let scenes = dir.join("scenes");
    run_ok(
        station()
            .args([
                "assembly", "render", "--seed", "5", "--frames", "2", "--depth", "--out",
            ])
            .arg(&scenes),
    );
    for f in [
        "frame_0000.png",
        "frame_0001.png",
        "depth_0000.png",
        "truth.jsonl",
        "camera.json",
    ] {
        assert!(scenes.join(f).is_file(), "{f} missing");
    }
    let truth = std::fs::read_to_string(scenes.join("truth.jsonl")).unwrap();
    let first: serde_json::Value = serde_json::from_str(truth.lines().next().unwrap()).unwrap();
    assert_eq!(first["frame"], "frame_0000.png");
    assert_eq!(first["parts"].as_array().unwrap().len(), 3);

    let gear = dir.join("gear");
    run_ok(
        station()
            .args(["parts", "templates", "--part", "gear", "--out"])
            .arg(&gear),
    );
    let list = std::fs::read_to_string(gear.join("templates.jsonl")).unwrap();
    assert!(
        list.lines().count() >= 300,
        "{} templates",
        list.lines().count()
    );
    let line: serde_json::Value = serde_json::from_str(list.lines().next().unwrap()).unwrap();
    for key in [
        "file",
        "mask",
        "part",
        "roll_deg",
        "tilt_deg",
        "rotation",
        "origin_px",
    ] {
        assert!(line.get(key).is_some(), "{key} missing in {line}");
    }
    let img = image::open(gear.join("0000.png")).unwrap();
    let mask = image::open(gear.join("0000_mask.png")).unwrap().to_luma8();
    assert_eq!(img.width(), mask.width());
    assert!(mask.pixels().all(|p| p.0[0] == 0 || p.0[0] == 255));

    let out = run_ok(
        station()
            .args(["parts", "detect", "--json", "--templates"])
            .arg(&gear)
            .arg("--camera-calibration")
            .arg(scenes.join("camera.json"))
            .arg(&scenes),
    );
    let lines: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(
        lines.len(),
        2,
        "one object per image (depth images skipped)"
    );
    for l in &lines {
        assert!(l["ms"].as_f64().unwrap() > 0.0);
        let parts = l["parts"].as_array().unwrap();
        assert_eq!(parts.len(), 1);
        assert_eq!(parts[0]["part"], "gear");
        assert!(parts[0]["box"].as_array().unwrap().len() == 4);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fn fails_with(cmd: &mut Command, needle: &str) {
    let out = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{cmd:?} should fail");
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        err.contains(needle),
        "{cmd:?}: expected {needle:?} in {err}"
    );
}

#[test]
fn bad_inputs_get_a_message() {
    let dir = scratch("bad");
    let junk = dir.join("junk.png");
    std::fs::write(&junk, b"not a png").unwrap();
    fails_with(
        station()
            .args(["parts", "detect", "--parts", "gear"])
            .arg(&junk),
        "cannot read the image",
    );
    fails_with(
        station()
            .args(["parts", "detect", "--parts", "bolt"])
            .arg(&junk),
        "unknown part",
    );
    let cam = dir.join("camera.json");
    std::fs::write(&cam, b"{\"intrinsics\": 3}").unwrap();
    fails_with(
        station()
            .args(["parts", "detect", "--camera-calibration"])
            .arg(&cam)
            .arg(&junk),
        "not a camera calibration",
    );
    fails_with(
        station()
            .args(["parts", "detect", "--templates"])
            .arg(&dir)
            .arg(&junk),
        "templates.jsonl",
    );
    let stl = dir.join("broken.stl");
    std::fs::write(&stl, [0u8; 90]).unwrap();
    fails_with(
        station()
            .args(["parts", "templates", "--out"])
            .arg(dir.join("o"))
            .arg("--part")
            .arg(&stl),
        "broken.stl",
    );
    fails_with(
        station()
            .args(["assembly", "render", "--size", "10x10", "--out"])
            .arg(Path::new(&dir).join("r")),
        "--size",
    );
    let _ = std::fs::remove_dir_all(&dir);
}
