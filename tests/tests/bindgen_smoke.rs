//! The browser's wasm-bindgen API, exercised through its own JavaScript glue in Node
//! (tests/js/bindgen_smoke.mjs). Skips with a notice when Node or a current www/pkg is
//! missing (scripts/build-wasm.sh writes it).

use hrc_tests::{bindgen_module_path, locate_or_build_module, workspace_root};
use std::process::Command;

#[test]
fn bindgen_api_works_from_javascript() {
    let Some(choice) = locate_or_build_module().expect("building or finding the wasm module")
    else {
        println!("SKIP: the wasm32-unknown-unknown target is not installed");
        return;
    };
    if choice.path != bindgen_module_path() {
        println!("SKIP: {}", choice.note);
        return;
    }
    let root = workspace_root();
    let out = match Command::new("node")
        .arg(root.join("tests/js/bindgen_smoke.mjs"))
        .arg(root.join("www/pkg"))
        .output()
    {
        Ok(o) => o,
        Err(e) => {
            println!("SKIP: node is not available ({e})");
            return;
        }
    };
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    println!("{text}");
    assert!(out.status.success(), "node smoke test failed:\n{text}");
    assert!(text.contains("bindgen smoke: ok"), "{text}");
}
