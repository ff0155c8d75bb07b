//! `assembly render --demo` end to end: a demonstration video with one truth line per
//! frame, every class present, camera.json and depth frames beside it.

use hrc_station::video::y4m::Y4mReader;
use std::collections::BTreeMap;
use std::process::Command;

#[test]
fn a_demo_renders_a_video_with_a_truth_line_per_frame() {
    let dir = std::env::temp_dir().join(format!("hrc-demo-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(env!("CARGO_BIN_EXE_hrc-station"))
        .args([
            "assembly", "render", "--demo", "--seed", "4", "--size", "160x120", "--depth", "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("frame"), "a progress line: {stderr}");

    let bytes = std::fs::read(dir.join("video.y4m")).unwrap();
    assert!(bytes.starts_with(b"YUV4MPEG2 W160 H120 F30:1 Ip A1:1 C420jpeg\n"));
    let mut video = Y4mReader::open(&dir.join("video.y4m")).unwrap();
    let mut frames = 0;
    while let Some(f) = video.next_frame().unwrap() {
        assert_eq!((f.width, f.height), (160, 120));
        frames += 1;
    }

    let truth = std::fs::read_to_string(dir.join("truth.jsonl")).unwrap();
    let lines: Vec<serde_json::Value> = truth
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), frames);
    assert!(frames >= 12 * 30, "{frames} frames");
    let mut classes = BTreeMap::new();
    for (i, l) in lines.iter().enumerate() {
        assert_eq!(l["frame"], i);
        *classes
            .entry(l["class"].as_str().unwrap().to_string())
            .or_insert(0) += 1;
        assert_eq!(l["joints"].as_array().unwrap().len(), 21);
        let parts = l["parts"].as_array().unwrap();
        assert_eq!(parts.len(), 3);
        assert!(parts
            .iter()
            .all(|p| p.get("z_mm").is_some() && p.get("x_mm").is_some()));
    }
    for c in ["screw", "insert", "other"] {
        assert!(
            classes.get(c).copied().unwrap_or(0) > 0,
            "{c} missing: {classes:?}"
        );
    }
    assert!(dir.join("camera.json").is_file());
    assert!(!dir.join("truth.jsonl.tmp").exists() && !dir.join("video.y4m.tmp").exists());
    let depth = std::fs::read_dir(dir.join("depth")).unwrap().count();
    assert_eq!(depth, frames);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn frames_with_demo_renders_a_prefix_and_zero_is_refused() {
    let dir = std::env::temp_dir().join(format!("hrc-demo-prefix-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let render = |frames: &str| {
        Command::new(env!("CARGO_BIN_EXE_hrc-station"))
            .args([
                "assembly", "render", "--demo", "--seed", "4", "--size", "160x120",
            ])
            .args(["--frames", frames, "--out"])
            .arg(&dir)
            .output()
            .unwrap()
    };
    let out = render("3");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let truth = std::fs::read_to_string(dir.join("truth.jsonl")).unwrap();
    assert_eq!(truth.lines().count(), 3);
    let mut video = Y4mReader::open(&dir.join("video.y4m")).unwrap();
    let mut frames = 0;
    while video.next_frame().unwrap().is_some() {
        frames += 1;
    }
    assert_eq!(frames, 3);
    let _ = std::fs::remove_dir_all(&dir);

    let out = render("0");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--frames 0"));
    assert!(!dir.exists(), "a refused render writes nothing");
}
