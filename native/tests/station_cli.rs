//! `hrc-station run` start-up as a user meets it: each missing or wrong piece of hardware is
//! named with what to do, and nothing moves. The servo bus is the simulator on a pty
//! (`hrc-station sim-bus`); there is no camera on the test machine.

mod servo_util;

use servo_util::{temp_link, Peer};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn station() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hrc-station"))
}

fn sim_bus(ids: &str) -> Peer {
    let link = temp_link("station");
    let mut cmd = station();
    cmd.args(["sim-bus", "--pty", "--ids", ids, "--link"])
        .arg(&link);
    Peer::start(cmd, link)
}

fn sample_config() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("station.toml")
}

fn run(args: &[&str], bus: Option<&Path>) -> (Output, String) {
    let log = std::env::temp_dir().join(format!("hrc-station-cli-{}.jsonl", std::process::id()));
    let mut cmd = station();
    cmd.arg("run")
        .arg("--config")
        .arg(sample_config())
        .arg("--log")
        .arg(&log)
        .args(args);
    if let Some(b) = bus {
        cmd.arg("--bus").arg(b);
    }
    output(&mut cmd)
}

/// Runs `cmd`; returns its output and what it printed (stdout, then stderr).
fn output(cmd: &mut Command) -> (Output, String) {
    let out = cmd.output().expect("run hrc-station");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (out, text)
}

#[test]
fn a_missing_camera_is_named_after_the_servos_answered() {
    let peer = sim_bus("11,12,13,14,15");
    let (out, text) = run(&["--camera", "/dev/video99"], Some(&peer.link));
    assert!(!out.status.success(), "{text}");
    assert!(
        text.contains("camera /dev/video99: no such device"),
        "{text}"
    );
    assert!(text.contains("ls /dev/video*"), "{text}");
}

#[test]
fn something_that_is_not_a_camera_is_named() {
    let peer = sim_bus("11,12,13,14,15");
    let (out, text) = run(&["--camera", "/dev/null"], Some(&peer.link));
    assert!(!out.status.success(), "{text}");
    assert!(
        text.contains("/dev/null is not a V4L2 video device"),
        "{text}"
    );
}

#[test]
fn absent_servos_are_listed_by_id() {
    let peer = sim_bus("11,12,13");
    let (out, text) = run(&["--camera", "/dev/video99"], Some(&peer.link));
    assert!(!out.status.success(), "{text}");
    assert!(text.contains("servos not answering"), "{text}");
    assert!(text.contains("14 (") && text.contains("15 ("), "{text}");
    assert!(
        text.contains("answering: 11 (fw 48), 12 (fw 48), 13 (fw 48)"),
        "{text}"
    );
    // The check comes before the camera is even opened.
    assert!(!text.contains("/dev/video99"), "{text}");
}

#[test]
fn a_silent_bus_says_check_the_power() {
    // A bus with servos at other IDs: nobody answers 11–15.
    let peer = sim_bus("1,2");
    let (out, text) = run(&["--camera", "/dev/video99"], Some(&peer.link));
    assert!(!out.status.success(), "{text}");
    assert!(text.contains("no servo answered"), "{text}");
    assert!(text.contains("12 V"), "{text}");
}

#[test]
fn a_missing_bus_port_is_named() {
    let (out, text) = run(
        &["--camera", "/dev/video99"],
        Some(Path::new("/dev/ttyUSB99")),
    );
    assert!(!out.status.success(), "{text}");
    assert!(text.contains("/dev/ttyUSB99"), "{text}");
}

#[test]
fn a_missing_config_is_named() {
    let out = station()
        .args(["run", "--config", "/nonexistent/station.toml"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("/nonexistent/station.toml"), "{err}");
}

#[test]
fn a_recognizer_config_out_of_range_is_named_before_any_hardware() {
    let sample = std::fs::read_to_string(sample_config()).unwrap();
    assert!(
        sample.contains("\n[recognizer]"),
        "the sample has no [recognizer] table"
    );
    let bad = sample.replacen(
        "\n[recognizer]",
        "\n[recognizer]\nmin_cr_minus_cb = 300\n",
        1,
    );
    let file =
        std::env::temp_dir().join(format!("hrc-station-bad-rec-{}.toml", std::process::id()));
    std::fs::write(&file, bad).unwrap();
    let camera: &[&str] = &["--camera", "/dev/video99"];
    for (cmd, more) in [
        ("run", camera),
        ("sim", &[][..]),
        ("calibrate", camera),
        ("background", camera),
    ] {
        let (out, text) = output(station().args([cmd, "--config"]).arg(&file).args(more));
        assert!(!out.status.success(), "{cmd}: {text}");
        assert!(
            text.contains("recognizer.min_cr_minus_cb: 300 is out of range -255..=255"),
            "{cmd}: {text}"
        );
        // Refused at loading: no camera, bus or model was looked for.
        for opened in ["/dev/video99", "servo", "landmark"] {
            assert!(
                !text.contains(opened),
                "{cmd} got as far as {opened}: {text}"
            );
        }
    }
    let _ = std::fs::remove_file(&file);
}

#[test]
fn a_missing_skin_calibration_is_named_before_any_hardware() {
    let (out, text) = run(
        &[
            "--no-model",
            "--camera",
            "/dev/video99",
            "--skin-calibration",
            "/nonexistent/skin.json",
        ],
        Some(Path::new("/dev/ttyUSB99")),
    );
    assert!(!out.status.success(), "{text}");
    assert!(
        text.contains("skin calibration /nonexistent/skin.json"),
        "{text}"
    );
    assert!(text.contains("hrc-station calibrate"), "{text}");
    assert!(!text.contains("ttyUSB99"), "{text}");
}

/// Runs `args` (a capture command) with `--camera /dev/video99 --config <sample> --out FILE`:
/// it must fail, name the missing camera and write nothing; returns what it printed.
fn capture_without_camera(args: &[&str], file: &Path) -> String {
    let (out, text) = output(
        station()
            .args(args)
            .args(["--camera", "/dev/video99", "--config"])
            .arg(sample_config())
            .arg("--out")
            .arg(file),
    );
    assert!(!out.status.success(), "{text}");
    assert!(
        text.contains("camera /dev/video99: no such device"),
        "{text}"
    );
    assert!(!file.exists());
    text
}

#[test]
fn calibrate_names_a_missing_camera_and_writes_nothing() {
    let file = std::env::temp_dir().join(format!("hrc-calibrate-cli-{}.json", std::process::id()));
    capture_without_camera(&["calibrate", "--no-model"], &file);
}

#[test]
fn calibrate_names_a_missing_background_before_the_camera_and_writes_nothing() {
    let file = std::env::temp_dir().join(format!("hrc-calibrate-bg-{}.json", std::process::id()));
    let (out, text) = output(
        station()
            .args(["calibrate", "--no-model", "--camera", "/dev/video99"])
            .args(["--background", "/nonexistent/empty.png", "--config"])
            .arg(sample_config())
            .arg("--out")
            .arg(&file),
    );
    assert!(!out.status.success(), "{text}");
    assert!(
        text.contains("reference of the empty scene /nonexistent/empty.png"),
        "{text}"
    );
    assert!(!text.contains("video99"), "{text}");
    assert!(!file.exists());
}

#[test]
fn background_names_a_missing_camera_and_writes_nothing() {
    let file = std::env::temp_dir().join(format!("hrc-background-cli-{}.png", std::process::id()));
    let text = capture_without_camera(&["background"], &file);
    assert!(text.contains("ls /dev/video*"), "{text}");
}

#[test]
fn a_missing_or_corrupt_background_is_named_before_any_hardware() {
    let corrupt =
        std::env::temp_dir().join(format!("hrc-background-bad-{}.png", std::process::id()));
    std::fs::write(&corrupt, b"GIF89a").unwrap();
    for (file, what) in [
        (
            Path::new("/nonexistent/empty.png").to_path_buf(),
            "reference of the empty scene /nonexistent/empty.png",
        ),
        (corrupt.clone(), "is not a readable PNG image"),
    ] {
        let (out, text) = run(
            &[
                "--no-model",
                "--camera",
                "/dev/video99",
                "--background",
                file.to_str().unwrap(),
            ],
            Some(Path::new("/dev/ttyUSB99")),
        );
        assert!(!out.status.success(), "{text}");
        assert!(text.contains(what), "{text}");
        assert!(text.contains("hrc-station background"), "{text}");
        assert!(!text.contains("ttyUSB99"), "{text}");
    }
    let _ = std::fs::remove_file(&corrupt);
}

/// The commands with `--move-arm` (with their first flags), and the file each writes.
const MOVE_ARM: [(&[&str], &str); 2] = [
    (&["background"], "background.png"),
    (&["calibrate", "--no-model"], "skin-calibration.json"),
];

/// `hrc-station COMMAND --move-arm` (`command` with its first flags, from [`MOVE_ARM`]) with
/// a station.toml of `text` (written to a temporary file) and `args`, the camera missing,
/// told to write `file_name`: returns the output, what it printed and that file.
fn move_arm(
    (command, file_name): (&[&str], &str),
    tag: &str,
    text: &str,
    args: &[&str],
) -> (Output, String, PathBuf) {
    let dir = std::env::temp_dir().join(format!(
        "hrc-move-arm-{}-{tag}-{}",
        command[0],
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("station.toml");
    std::fs::write(&config, text).unwrap();
    let file = dir.join(file_name);
    let (out, text) = output(
        station()
            .args(command)
            .args(["--move-arm", "--camera", "/dev/video99", "--config"])
            .arg(&config)
            .arg("--out")
            .arg(&file)
            .args(args),
    );
    (out, text, file)
}

#[test]
fn move_arm_names_an_unusable_bus_before_the_camera_and_writes_nothing() {
    for command in MOVE_ARM {
        let (out, text, file) = move_arm(command, "bus", "[bus]\npath = \"/dev/ttyUSB99\"\n", &[]);
        assert!(!out.status.success(), "{text}");
        assert!(
            text.contains("servo bus") && text.contains("/dev/ttyUSB99"),
            "{text}"
        );
        assert!(!text.contains("/dev/video99"), "{text}");
        assert!(!file.exists());
        // --bus names the port over the config's.
        let (out, text, file) = move_arm(command, "flag", "", &["--bus", "/dev/ttyUSB98"]);
        assert!(!out.status.success(), "{text}");
        assert!(text.contains("/dev/ttyUSB98"), "{text}");
        assert!(!file.exists());
    }
}

#[test]
fn move_arm_refuses_an_unreachable_present_pose_before_any_hardware() {
    let toml = "[bus]\npath = \"/dev/ttyUSB99\"\n\n[layout.present]\nx_mm = 600.0\ny_mm = 0.0\n\
                z_mm = 200.0\npitch_deg = 0.0\n";
    for command in MOVE_ARM {
        let (out, text, file) = move_arm(command, "present", toml, &[]);
        assert!(!out.status.success(), "{text}");
        assert!(text.contains("layout.present: unreachable"), "{text}");
        assert!(!text.contains("ttyUSB99"), "{text}");
        assert!(!file.exists());
    }
}

#[test]
fn bus_is_only_for_move_arm() {
    for (command, _) in MOVE_ARM {
        let out = station()
            .args(command)
            .args(["--bus", "/dev/ttyUSB99"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{command:?}: {err}");
        assert!(err.contains("--move-arm"), "{err}");
    }
}

#[test]
fn move_arm_connects_the_servos_then_names_the_missing_camera() {
    for (command, file_name) in MOVE_ARM {
        let peer = sim_bus("11,12,13,14,15");
        let file = std::env::temp_dir().join(format!(
            "hrc-move-arm-pty-{}-{file_name}",
            std::process::id()
        ));
        let link = peer.link.to_str().unwrap();
        let args = [command, &["--move-arm", "--bus", link]].concat();
        let text = capture_without_camera(&args, &file);
        // The servos were set up (nothing moved: the camera is opened before the first move).
        assert!(!text.contains("servos not answering"), "{text}");
        assert!(!text.contains("arm: moving"), "{text}");
    }
}
